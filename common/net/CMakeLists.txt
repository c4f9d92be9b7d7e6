# ls_net: publisher, subscriber, relay, CURVE/ZAP, heartbeats (cppzmq).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
file(GLOB LS_NET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(LS_NET_SOURCES)
  add_library(ls_net STATIC ${LS_NET_SOURCES})
  target_include_directories(ls_net PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ls_net PUBLIC ls_core PkgConfig::ZMQ PRIVATE ls_warnings)
endif()
