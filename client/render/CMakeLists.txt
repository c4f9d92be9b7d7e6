# ls_render: GL context (GLFW window or headless EGL), scene (assimp), lighting, shadows, tone
# mapping, image output (libpng, OpenEXR). Depends on ls_core only; GL and EGL come through
# libepoxy. Every dependency is looked up here and a missing one stops the configure with one
# line that names the Debian package (deploy/install-deps.sh installs them all).
find_package(PkgConfig REQUIRED)
set(ls_render_missing "")
pkg_check_modules(EPOXY IMPORTED_TARGET epoxy)
if(NOT EPOXY_FOUND)
  list(APPEND ls_render_missing "libepoxy (libepoxy-dev)")
endif()
pkg_check_modules(EGL IMPORTED_TARGET egl)
if(NOT EGL_FOUND)
  list(APPEND ls_render_missing "EGL (libegl-dev)")
endif()
find_package(OpenGL QUIET COMPONENTS OpenGL)
if(NOT OpenGL_OpenGL_FOUND)
  list(APPEND ls_render_missing "OpenGL (libgl-dev / libopengl-dev)")
endif()
find_package(glfw3 3.3 QUIET)
if(NOT glfw3_FOUND)
  list(APPEND ls_render_missing "GLFW >= 3.3 (libglfw3-dev)")
endif()
find_package(assimp QUIET)
if(NOT assimp_FOUND)
  list(APPEND ls_render_missing "assimp (libassimp-dev)")
endif()
find_package(PNG QUIET)
if(NOT PNG_FOUND)
  list(APPEND ls_render_missing "libpng (libpng-dev)")
endif()
find_package(OpenEXR 3 QUIET)
if(NOT OpenEXR_FOUND)
  list(APPEND ls_render_missing "OpenEXR >= 3 (libopenexr-dev)")
endif()
if(ls_render_missing)
  string(REPLACE ";" ", " ls_render_missing "${ls_render_missing}")
  message(FATAL_ERROR "ls_render: missing ${ls_render_missing}; run deploy/install-deps.sh or "
                      "configure with -DLS_BUILD_CLIENT=OFF")
endif()

file(GLOB LS_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ls_render STATIC ${LS_RENDER_SOURCES})
target_include_directories(ls_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_render PUBLIC ls_core
                                PRIVATE ls_warnings PkgConfig::EPOXY PkgConfig::EGL glfw
                                        assimp::assimp PNG::PNG OpenEXR::OpenEXR)
# The built-in scene's bunny: data/models/bunny.glb in the source tree (LS_DATA_DIR), looked up
# at run time, so the installed client can be pointed elsewhere (Scene::builtIn's dataDir).
target_compile_definitions(ls_render PRIVATE LS_RENDER_DATA_DIR="${LS_DATA_DIR}")
message(STATUS "ls_render: epoxy ${EPOXY_VERSION}, EGL ${EGL_VERSION}, GLFW ${glfw3_VERSION}, "
               "assimp ${assimp_VERSION}, OpenEXR ${OpenEXR_VERSION}")

# The glossy-set rule's measurement (bench/render/glossy_sets_bench.cpp): the bundled maps come
# through ls_io, so it is built when the server's libraries are.
if(LS_BUILD_BENCH AND TARGET ls_io)
  add_executable(glossy_sets_bench ${CMAKE_SOURCE_DIR}/bench/render/glossy_sets_bench.cpp)
  target_link_libraries(glossy_sets_bench PRIVATE ls_render ls_io ls_warnings)
  target_compile_definitions(glossy_sets_bench PRIVATE LS_DATA_DIR="${LS_DATA_DIR}")
  set_target_properties(glossy_sets_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  # The shadow error of hard against extent-sized shadows (bench/render/shadow_error_bench.cpp).
  add_executable(shadow_error_bench ${CMAKE_SOURCE_DIR}/bench/render/shadow_error_bench.cpp)
  target_link_libraries(shadow_error_bench PRIVATE ls_render ls_io ls_warnings)
  target_compile_definitions(shadow_error_bench PRIVATE LS_DATA_DIR="${LS_DATA_DIR}")
  set_target_properties(shadow_error_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endif()
