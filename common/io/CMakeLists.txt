# ls_io: image files (OpenCV imgcodecs), preview pictures; the JSON light lists (ls_lightjson)
# come with it for its users.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc videoio)

file(GLOB LS_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ls_io STATIC ${LS_IO_SOURCES})
target_include_directories(ls_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_io PUBLIC ls_core ls_lightjson PRIVATE ls_warnings ${OpenCV_LIBS})
