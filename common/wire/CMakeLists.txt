# ls_wire: LightSet <-> messages: quantisation, layers, validation of untrusted bytes.
file(GLOB LS_WIRE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
find_package(PkgConfig REQUIRED)
# zstd: the environment image's compression (environment.h), as the recorder's chunks.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
if(LS_WIRE_SOURCES AND TARGET ls_proto)
  add_library(ls_wire STATIC ${LS_WIRE_SOURCES})
  target_include_directories(ls_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  # The generated protobuf code is an implementation detail: no header under include/ names a
  # protobuf type (the messages are bytes at this interface), so ls_proto is linked PRIVATE and
  # users of ls_wire neither see its include directory nor compile against protobuf headers.
  # Code that uses the generated messages itself (tests/wire/frame_test.cpp) links ls_proto.
  target_link_libraries(ls_wire PUBLIC ls_core PRIVATE ls_proto PkgConfig::ZSTD ls_warnings)
endif()
