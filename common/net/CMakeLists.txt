# ls_net: publisher, subscriber, relay, CURVE/ZAP, heartbeats (cppzmq).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
file(GLOB LS_NET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(LS_NET_SOURCES AND TARGET ls_wire)
  add_library(ls_net STATIC ${LS_NET_SOURCES})
  target_include_directories(ls_net PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/internal)
  # ls_net uses ls_wire (DESIGN.md): topic names and the frame-level StreamClient. libzmq is a
  # private dependency: no public header includes <zmq.hpp> (a Context is passed instead).
  target_link_libraries(ls_net PUBLIC ls_core ls_wire PRIVATE PkgConfig::ZMQ ls_warnings)
  # Tests and tools that need a raw socket on a Context's libzmq context (internal/).
  add_library(ls_net_internal INTERFACE)
  target_include_directories(ls_net_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/internal)
  target_link_libraries(ls_net_internal INTERFACE ls_net PkgConfig::ZMQ)
endif()

# The network benchmark lives in bench/net/ (not globbed by bench/CMakeLists.txt, which links
# only ls_core/ls_io) and is defined here, next to the library it measures.
if(LS_BUILD_BENCH AND TARGET ls_net)
  find_package(benchmark REQUIRED)
  add_executable(net_bench ${CMAKE_SOURCE_DIR}/bench/net/net_bench.cpp)
  target_link_libraries(net_bench PRIVATE ls_net ls_warnings benchmark::benchmark)
  set_target_properties(net_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endif()
