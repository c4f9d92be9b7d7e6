# ls_lightjson: light lists as JSON (read and write), over ls_core and nlohmann_json. No OpenCV:
# the render client (ls_client) reads its --lights-json lists with it, and ls_io re-exports it
# for the server's commands.
find_package(nlohmann_json 3 REQUIRED)

add_library(ls_lightjson STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/light_json.cpp)
target_include_directories(ls_lightjson PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_lightjson PUBLIC ls_core PRIVATE ls_warnings nlohmann_json::nlohmann_json)
