# ls_io: image files (OpenCV imgcodecs), JSON light lists, preview pictures.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc videoio)
find_package(nlohmann_json 3 REQUIRED)

file(GLOB LS_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ls_io STATIC ${LS_IO_SOURCES})
target_include_directories(ls_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_io PUBLIC ls_core PRIVATE ls_warnings ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
