# One INTERFACE target carries the project's warning flags; every target links it.
add_library(ls_warnings INTERFACE)
target_compile_options(ls_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
  -Wimplicit-fallthrough)
if(LS_WERROR)
  target_compile_options(ls_warnings INTERFACE -Werror)
endif()
# GCC 12 reports false -Wrestrict positives on std::string concatenation at -O3 (GCC bug 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(ls_warnings INTERFACE -Wno-restrict)
endif()
