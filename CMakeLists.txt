cmake_minimum_required(VERSION 3.25)
project(lightstream VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(LS_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(LS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LS_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(LS_BUILD_SERVER "Build the capture server (needs OpenCV)" ON)
option(LS_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(LS_BUILD_CLIENT "Build the GL render client (needs GL, EGL, libepoxy, GLFW, assimp, libpng, OpenEXR; no OpenCV)" ON)

include(cmake/Warnings.cmake)
if(LS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Source folder of the bundled sample data, for tests and the demo.
set(LS_DATA_DIR ${CMAKE_SOURCE_DIR}/data)

add_subdirectory(common/core)
add_subdirectory(common/sysd)  # sd_notify for the systemd units (deploy/systemd)
add_subdirectory(common/lightjson)  # JSON light lists, no OpenCV (server and client)
option(LS_BUILD_NETWORK "Build the wire format and the network layer (protobuf, ZeroMQ)" ON)
add_subdirectory(common/cli)   # ls_cli: the command-line contract (CLI11) of every program
if(LS_BUILD_NETWORK)
  add_subdirectory(proto)
  add_subdirectory(common/wire)
  add_subdirectory(common/net)
  add_subdirectory(common/record)
endif()
if(LS_BUILD_SERVER)
  add_subdirectory(common/io)
  add_subdirectory(server/capture)
  if(LS_BUILD_NETWORK)
    add_subdirectory(server/stream)
    add_subdirectory(server/bench)  # ls_bench_suite: the bench suites and the report
  endif()
  add_subdirectory(server)
  add_subdirectory(tools/data)  # hdr_convert: EXR <-> PFM for the data repair scripts
endif()

if(LS_BUILD_CLIENT)
  add_subdirectory(client)
endif()

if(LS_FUZZ)  # libFuzzer targets, clang only: see fuzz/CMakeLists.txt
  add_subdirectory(fuzz)
endif()

if(LS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LS_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# deploy/build.sh --main (a build from scratch) compiles these targets as unity batches: their
# files each include CLI11, spdlog, nlohmann-json, OpenCV or protobuf headers, so a batch of 16
# costs little more than one file (issue 23: the main job's build 287 s -> see docs/results.md).
# ls_core and ls_wire stay one object per file (their files' private helpers share names).
# Incremental builds keep one object per file (OFF by default).
option(LS_UNITY_BUILD "Compile the heavy-header targets as unity batches (faster from scratch)" OFF)
if(LS_UNITY_BUILD)
  foreach(t lightstream-server lightstream-client ls_cli ls_cli_budget ls_net ls_record ls_io
            ls_capture ls_stream ls_bench_suite ls_render ls_client)
    if(TARGET ${t})
      set_target_properties(${t} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 16)
      # A batch includes every file, so GCC sees the files' anonymous-namespace types used by
      # their Impl classes as "included" and warns (-Wsubobject-linkage); one file per object
      # (every other build, CI's included) keeps the warning.
      if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
        target_compile_options(${t} PRIVATE -Wno-subobject-linkage)
      endif()
    endif()
  endforeach()
endif()

include(cmake/Packaging.cmake)  # install layout, systemd units, CPack .deb (server, client)

message(STATUS "lightstream ${PROJECT_VERSION}: server=${LS_BUILD_SERVER} client=${LS_BUILD_CLIENT} tests=${LS_BUILD_TESTS} bench=${LS_BUILD_BENCH} werror=${LS_WERROR}")
