# ls_sysd: readiness, status, watchdog and stopping notifications to systemd (sd_notify) for the
# long-running commands (serve, relay, record, the render client). libsystemd is optional: without
# it every call is a no-op and a service started with NOTIFY_SOCKET says so once.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD IMPORTED_TARGET libsystemd)
add_library(ls_sysd STATIC src/notifier.cpp)
target_include_directories(ls_sysd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ls_sysd PRIVATE ls_warnings)
if(SYSTEMD_FOUND)
  target_link_libraries(ls_sysd PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(ls_sysd PRIVATE LS_HAVE_LIBSYSTEMD=1)
  set(LS_HAVE_LIBSYSTEMD ON CACHE INTERNAL "libsystemd found (sd_notify)")
  message(STATUS "ls_sysd: libsystemd ${SYSTEMD_VERSION} found: Type=notify units get READY/WATCHDOG")
else()
  set(LS_HAVE_LIBSYSTEMD OFF CACHE INTERNAL "libsystemd found (sd_notify)")
  message(STATUS "ls_sysd: libsystemd NOT found (Debian: libsystemd-dev): sd_notify calls are "
                 "no-ops; the Type=notify units in deploy/systemd need it")
endif()
