# The capture server: command line over ls_core and ls_io. Never GL.
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

file(GLOB LS_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(lightstream-server ${LS_SERVER_SOURCES})
target_link_libraries(lightstream-server PRIVATE ls_core ls_io ls_capture ls_bench_suite ls_stream ls_wire ls_net ls_record ls_sysd ls_cli ls_cli_budget ls_warnings nlohmann_json::nlohmann_json CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(lightstream-server PRIVATE
  LS_VERSION="${PROJECT_VERSION}" LS_DATA_DIR="${LS_DATA_DIR}"
  LS_REPORT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/report/make_report.py")
install(TARGETS lightstream-server RUNTIME DESTINATION bin COMPONENT server)
# bench --report's plot and page generator (run by /usr/bin/python3 with python3-matplotlib);
# an installed server finds it at <prefix>/share/lightstream/make_report.py.
install(FILES ${PROJECT_SOURCE_DIR}/tools/report/make_report.py DESTINATION share/lightstream
        COMPONENT server)
# GCC 12 at -O2 reports a false -Wnull-dereference inside libstdc++'s string move, inlined from
# CLI11 2.1's detail::split (set_config in main.cpp); the warning stays on everywhere else.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set_source_files_properties(src/main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
endif()
