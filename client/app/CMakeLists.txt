# ls_client: the render node's application layer (the ClientApp loop, the frame-time budget
# controller, the stats summary, light lists read at start-up) over ls_render and ls_net.
# ls_lightjson (JSON light lists, no OpenCV) is used only at start-up, never in the frame loop.
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB LS_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ls_client STATIC ${LS_CLIENT_SOURCES})
target_include_directories(ls_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_client PUBLIC ls_core ls_render ls_wire ls_net
                                PRIVATE ls_lightjson ls_sysd ls_warnings spdlog::spdlog nlohmann_json::nlohmann_json)
