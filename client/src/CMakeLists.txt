# lightstream-client: the render node's command line (main only fills ClientOptions).
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
# budget_options.cpp: the budget options shared with listen (until ls_cli, common/cli, has it)
add_executable(lightstream-client ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp
               ${CMAKE_SOURCE_DIR}/common/cli/src/budget_options.cpp)
target_include_directories(lightstream-client PRIVATE ${CMAKE_SOURCE_DIR}/common/cli/include)
target_link_libraries(lightstream-client PRIVATE ls_client ls_warnings CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(lightstream-client PRIVATE LS_VERSION="${PROJECT_VERSION}")
install(TARGETS lightstream-client RUNTIME DESTINATION bin COMPONENT client)
