# ls_stream: the capture server's frame loop (StreamServer): capture pipeline -> FrameProcessor ->
# StreamWriter -> any MessageSink. No ZeroMQ here: the Publisher is handed in as a sink.
find_package(spdlog REQUIRED)
add_library(ls_stream STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/stream_server.cpp)
target_include_directories(ls_stream PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_stream PUBLIC ls_core ls_wire ls_capture PRIVATE ls_warnings spdlog::spdlog)
