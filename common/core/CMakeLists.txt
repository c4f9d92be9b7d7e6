# ls_core: scene-free maths. Standard library, GLM and header-only nanoflann only:
# no I/O, no GL, no network, no protobuf.
find_package(glm REQUIRED)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
find_path(LIQUID_INCLUDE_DIR liquid/liquid.h REQUIRED)
find_library(LIQUID_LIBRARY liquid REQUIRED)

file(GLOB LS_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ls_core STATIC ${LS_CORE_SOURCES})
target_include_directories(ls_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                   PRIVATE ${NANOFLANN_INCLUDE_DIR} ${LIQUID_INCLUDE_DIR})
target_link_libraries(ls_core PUBLIC glm::glm PRIVATE ls_warnings ${LIQUID_LIBRARY})
target_compile_definitions(ls_core PUBLIC GLM_FORCE_XYZW_ONLY)
