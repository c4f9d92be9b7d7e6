# ls_stream: the capture server's frame loop (StreamServer): capture pipeline -> FrameProcessor ->
# StreamWriter -> any MessageSink. No ZeroMQ here: the Publisher is handed in as a sink.
find_package(spdlog REQUIRED)
add_library(ls_stream STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/stream_server.cpp)
target_include_directories(ls_stream PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_stream PUBLIC ls_core ls_wire ls_capture PRIVATE ls_warnings spdlog::spdlog)

# Camera -> socket benchmark (bench/stream/), defined next to the library it measures.
if(LS_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(stream_bench ${CMAKE_SOURCE_DIR}/bench/stream/stream_bench.cpp)
  target_link_libraries(stream_bench PRIVATE ls_stream ls_warnings benchmark::benchmark)
  target_compile_definitions(stream_bench PRIVATE LS_DATA_DIR="${LS_DATA_DIR}")
  set_target_properties(stream_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endif()
