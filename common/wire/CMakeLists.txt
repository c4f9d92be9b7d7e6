# ls_wire: LightSet <-> messages: quantisation, layers, validation of untrusted bytes.
file(GLOB LS_WIRE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(LS_WIRE_SOURCES AND TARGET ls_proto)
  add_library(ls_wire STATIC ${LS_WIRE_SOURCES})
  target_include_directories(ls_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ls_wire PUBLIC ls_core ls_proto PRIVATE ls_warnings)
endif()
