# ls_cli: the command-line contract shared by lightstream-server and lightstream-client (CLI11):
# one-line errors and exit codes, typed enum options from one name table per enum, range checks,
# deprecated option names that warn, unknown config keys refused. No OpenCV, no network.
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
add_library(ls_cli STATIC src/contract.cpp src/options.cpp)
target_include_directories(ls_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_cli PUBLIC ls_core CLI11::CLI11 PRIVATE ls_warnings spdlog::spdlog)
# ls_cli_budget: addBudgetOptions (budget_options.h), the receive-budget options of listen,
# record and lightstream-client, registered once over ls_wire's BudgetRequest; apart from ls_cli
# so that ls_cli itself stays free of the network layer.
if(LS_BUILD_NETWORK)
  add_library(ls_cli_budget STATIC src/budget_options.cpp)
  target_include_directories(ls_cli_budget PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ls_cli_budget PUBLIC ls_cli ls_wire PRIVATE ls_warnings)
endif()
