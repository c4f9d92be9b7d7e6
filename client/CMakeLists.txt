# client/: the GL render node. ls_render (client/render, owned by the renderer) is the GL library;
# ls_client (client/app) and the lightstream-client executable (client/src) are added when
# present. Nothing here needs OpenCV or a camera SDK.
add_subdirectory(render)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/CMakeLists.txt)
  add_subdirectory(app)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/CMakeLists.txt)
  add_subdirectory(src)
endif()

# The renderer's frame-time benchmark (bench/render/render_bench.cpp, Google Benchmark, headless
# EGL): built here, next to the library it measures, into build/bench like the others.
if(LS_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(render_bench ${CMAKE_SOURCE_DIR}/bench/render/render_bench.cpp)
  target_link_libraries(render_bench PRIVATE ls_render ls_warnings benchmark::benchmark)
  set_target_properties(render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endif()
