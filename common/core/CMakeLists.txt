# ls_core: scene-free maths. Standard library, GLM, header-only nanoflann and (privately, for the
# filter design) liquid-dsp: no I/O, no GL, no network, no protobuf.
find_package(glm REQUIRED)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
# liquid-dsp designs the FIR filters (Parks-McClellan). It is private to ls_core: only
# src/remez_liquid.cpp includes it (behind src/remez.h), no public header does, and it is linked
# PRIVATE, so it is not part of ls_core's usage requirements (a static ls_core still names it as
# a link-only dependency, which CMake adds to the final link).
find_path(LIQUID_INCLUDE_DIR liquid/liquid.h REQUIRED)
find_library(LIQUID_LIBRARY liquid REQUIRED)
if(NOT TARGET ls::liquid)
  add_library(ls::liquid UNKNOWN IMPORTED GLOBAL)
  set_target_properties(ls::liquid PROPERTIES IMPORTED_LOCATION ${LIQUID_LIBRARY}
                                              INTERFACE_INCLUDE_DIRECTORIES ${LIQUID_INCLUDE_DIR})
endif()

file(GLOB LS_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ls_core STATIC ${LS_CORE_SOURCES})
target_include_directories(ls_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                   PRIVATE ${NANOFLANN_INCLUDE_DIR})
target_link_libraries(ls_core PUBLIC glm::glm PRIVATE ls_warnings ls::liquid)
target_compile_definitions(ls_core PUBLIC GLM_FORCE_XYZW_ONLY)

# Internal invariants (ls/core/check.h): LS_DCHECK is on in Debug and RelWithDebInfo builds (the
# sanitizer configuration of deploy/test.sh is one) and off in Release, unless LS_DCHECKS says
# otherwise. The definition is PUBLIC: the inline functions of the headers (LightSet) are
# compiled the same way in ls_core and in everything that links it, tests included, so there is
# one definition of each.
set(LS_DCHECKS AUTO CACHE STRING "LS_DCHECK invariants: ON, OFF or AUTO (on unless Release/MinSizeRel)")
set_property(CACHE LS_DCHECKS PROPERTY STRINGS AUTO ON OFF)
if(LS_DCHECKS STREQUAL "AUTO")
  if(CMAKE_BUILD_TYPE MATCHES "^(Release|MinSizeRel)$")
    set(ls_dchecks OFF)
  else()
    set(ls_dchecks ON)
  endif()
else()
  set(ls_dchecks ${LS_DCHECKS})
endif()
target_compile_definitions(ls_core PUBLIC LS_DCHECKS=$<BOOL:${ls_dchecks}>)
message(STATUS "ls_core: LS_DCHECK ${ls_dchecks}")

# The cell search's and the tempered map's vector loops take square roots of clamped
# (non-negative) values: without
# errno, g++ vectorises them (nothing in the project reads errno after a maths call).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/cell_weights.cpp
                            ${CMAKE_CURRENT_SOURCE_DIR}/src/polar_map.cpp
                            PROPERTIES COMPILE_OPTIONS -fno-math-errno)
