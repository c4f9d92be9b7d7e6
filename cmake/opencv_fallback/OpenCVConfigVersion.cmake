# The version of the installed OpenCV is not checked here; ls_io needs 4.x core/imgcodecs.
set(PACKAGE_VERSION 4)
set(PACKAGE_VERSION_COMPATIBLE TRUE)
