# ls_proto: the versioned wire schema (lightstream.v1), generated with protoc.
find_package(Protobuf REQUIRED)
file(GLOB LS_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lightstream/v1/*.proto)
if(LS_PROTO_FILES)
  add_library(ls_proto STATIC)
  target_sources(ls_proto PRIVATE ${LS_PROTO_FILES})
  protobuf_generate(TARGET ls_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                    PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
  target_include_directories(ls_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(ls_proto PUBLIC protobuf::libprotobuf)
  set_target_properties(ls_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()
