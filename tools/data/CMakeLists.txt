# Data tools: not part of the product. hdr_convert bridges EXR and PFM for the numpy repair of
# the bundled maps (tools/data/repair_park.py, data/README.md).
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
add_executable(hdr_convert hdr_convert.cpp)
target_link_libraries(hdr_convert PRIVATE ls_io ls_warnings ${OpenCV_LIBS})
