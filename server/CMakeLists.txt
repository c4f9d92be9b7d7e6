# The capture server: command line over ls_core and ls_io. Never GL.
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

file(GLOB LS_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(lightstream-server ${LS_SERVER_SOURCES})
target_link_libraries(lightstream-server PRIVATE ls_core ls_io ls_capture ls_stream ls_wire ls_net ls_record ls_warnings nlohmann_json::nlohmann_json CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(lightstream-server PRIVATE
  LS_VERSION="${PROJECT_VERSION}" LS_DATA_DIR="${LS_DATA_DIR}")
install(TARGETS lightstream-server RUNTIME DESTINATION bin)
