# ls_record: recordings of the wire stream. Two layers: the generic MCAP format (mcap_file.h:
# writer, reader, recovery; no lightstream types) and the take layer on it (mcap.h, take.h,
# recorder.h, player.h: topics, schemas, the stream tracker, inspect, export, Recorder, Player).
# Written from the public
# MCAP specification; zstd chunk compression through Debian's libzstd. No network, no OpenCV.
find_package(PkgConfig REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)  # ThreadedRecorder's writer thread
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
file(GLOB LS_RECORD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(LS_RECORD_SOURCES AND TARGET ls_wire)
  add_library(ls_record STATIC ${LS_RECORD_SOURCES})
  target_include_directories(ls_record PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ls_record PUBLIC ls_core ls_wire PRIVATE ls_proto PkgConfig::ZSTD Threads::Threads ls_warnings spdlog::spdlog nlohmann_json::nlohmann_json)
endif()

# The recording benchmark lives in bench/record/ and is defined here, next to its library.
if(LS_BUILD_BENCH AND TARGET ls_record)
  find_package(benchmark REQUIRED)
  add_executable(record_bench ${CMAKE_SOURCE_DIR}/bench/record/record_bench.cpp)
  target_link_libraries(record_bench PRIVATE ls_record ls_wire ls_warnings benchmark::benchmark)
  set_target_properties(record_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endif()
