# client/: the GL render node. ls_render (client/render, owned by the renderer) is the GL library;
# ls_client (client/app) and the lightstream-client executable (client/src) are added when
# present. Nothing here needs OpenCV or a camera SDK.
add_subdirectory(render)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/CMakeLists.txt)
  add_subdirectory(app)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/CMakeLists.txt)
  add_subdirectory(src)
endif()
