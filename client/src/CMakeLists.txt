# lightstream-client: the render node's command line (main only fills ClientOptions).
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
add_executable(lightstream-client ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(lightstream-client PRIVATE ls_client ls_cli ls_cli_budget ls_warnings CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(lightstream-client PRIVATE LS_VERSION="${PROJECT_VERSION}")
install(TARGETS lightstream-client RUNTIME DESTINATION bin COMPONENT client)
