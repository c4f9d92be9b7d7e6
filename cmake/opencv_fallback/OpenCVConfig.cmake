# Fallback OpenCV package config for systems that have the OpenCV module -dev packages
# (libopencv-core-dev, -imgproc-dev, -imgcodecs-dev) but not libopencv-dev, which alone ships
# OpenCVConfig.cmake (Debian 12 as set up here). Use: -DOpenCV_DIR=<repo>/cmake/opencv_fallback
# Defines imported targets opencv_<module> for core, imgproc and imgcodecs, and OpenCV_LIBS.
find_path(OpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
set(OpenCV_INCLUDE_DIRS ${OpenCV_INCLUDE_DIR})
set(OpenCV_LIBS)
foreach(m core imgproc imgcodecs)
  if(NOT TARGET opencv_${m})
    find_library(OpenCV_${m}_LIBRARY opencv_${m} REQUIRED)
    add_library(opencv_${m} SHARED IMPORTED)
    set_target_properties(opencv_${m} PROPERTIES
      IMPORTED_LOCATION ${OpenCV_${m}_LIBRARY}
      INTERFACE_INCLUDE_DIRECTORIES ${OpenCV_INCLUDE_DIR})
  endif()
  list(APPEND OpenCV_LIBS opencv_${m})
endforeach()
set(OpenCV_FOUND TRUE)
