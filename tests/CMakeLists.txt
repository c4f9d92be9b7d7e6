# One test executable per *_test.cpp, mirroring the code: tests/core/x_test.cpp tests
# common/core/src/x.cpp. Tests find bundled data through LS_DATA_DIR.
find_package(GTest REQUIRED)
include(GoogleTest)

# Python code generated from proto/ for the independent Python subscriber (tests/python).
if(TARGET ls_proto)
  set(py_out ${CMAKE_BINARY_DIR}/python/lightstream/v1/lightstream_pb2.py)
  add_custom_command(OUTPUT ${py_out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/python
    COMMAND ${Protobuf_PROTOC_EXECUTABLE} --python_out=${CMAKE_BINARY_DIR}/python
            -I ${CMAKE_SOURCE_DIR}/proto ${CMAKE_SOURCE_DIR}/proto/lightstream/v1/lightstream.proto
    DEPENDS ${CMAKE_SOURCE_DIR}/proto/lightstream/v1/lightstream.proto
    COMMENT "protoc --python_out (independent Python subscriber)")
  add_custom_target(ls_proto_python ALL DEPENDS ${py_out})
endif()

function(ls_add_tests folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(src ${sources})
    get_filename_component(name ${src} NAME_WE)
    set(target ${folder}_${name})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE ${ARGN} ls_warnings GTest::gtest GTest::gtest_main)
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${target} PRIVATE LS_DATA_DIR="${LS_DATA_DIR}"
                               LS_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                               LS_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                               LS_PY_PROTO_DIR="${CMAKE_BINARY_DIR}/python")
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    gtest_discover_tests(${target} TEST_PREFIX "${folder}." DISCOVERY_TIMEOUT 60
                         PROPERTIES TIMEOUT 300)
  endforeach()
endfunction()

ls_add_tests(core ls_core)
if(TARGET ls_wire)
  ls_add_tests(wire ls_wire)
endif()
if(TARGET ls_net)
  ls_add_tests(net ls_net ls_net_internal)
endif()
if(LS_BUILD_SERVER)
  ls_add_tests(io ls_io)
  # Command-line tests run the built executables; they write their inputs with OpenCV.
  find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
  ls_add_tests(capture ls_capture ${OpenCV_LIBS})
  if(LS_HAVE_ARAVIS)
    ls_add_tests(aravis ls_capture ${OpenCV_LIBS})
  endif()
  if(TARGET ls_stream)
    ls_add_tests(stream ls_stream ls_net ${OpenCV_LIBS})
  endif()
  ls_add_tests(cli ls_io ${OpenCV_LIBS})
  file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_test.cpp)
  foreach(src ${cli_tests})
    get_filename_component(name ${src} NAME_WE)
    add_dependencies(cli_${name} lightstream-server)
  endforeach()
endif()
