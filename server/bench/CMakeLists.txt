# ls_bench_suite: the bench suites (core, temporal, wire, extremes) and the report of
# `lightstream-server bench`, a product feature. Over ls_core, ls_io, ls_capture and ls_wire;
# never GL, no command line (the command, server/src/cmd_bench.cpp, only wires options).
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

file(GLOB LS_BENCH_SUITE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ls_bench_suite STATIC ${LS_BENCH_SUITE_SOURCES})
target_include_directories(ls_bench_suite PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_bench_suite PUBLIC ls_core
                      PRIVATE ls_io ls_capture ls_wire ls_warnings spdlog::spdlog
                              nlohmann_json::nlohmann_json)
target_compile_definitions(ls_bench_suite PRIVATE
  LS_DATA_DIR="${LS_DATA_DIR}"
  LS_REPORT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/report/make_report.py")
