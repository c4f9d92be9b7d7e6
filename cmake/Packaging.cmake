# Install layout, systemd units and .deb packages (CPack), for a studio (docs/operations.md).
#
#   cmake --build build --target package   ->  build/lightstream-server_<v>-1_<arch>.deb
#                                               build/lightstream-client_<v>-1_<arch>.deb
# Components: `server` (lightstream-server, the serve/relay/record units, their configs) and
# `client` (lightstream-client, its unit and config).
#
# The units name absolute paths (ExecStart=, EnvironmentFile=), so they are configured for the
# install prefix. A .deb installs under /usr: an unset CMAKE_INSTALL_PREFIX defaults to /usr here
# (not /usr/local), so `cmake --install` and the package agree.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix (the .deb packages use it too)" FORCE)
endif()
include(GNUInstallDirs)  # prefix /usr: sysconfdir /etc, localstatedir /var

set(LS_BINDIR ${CMAKE_INSTALL_FULL_BINDIR})
set(LS_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/lightstream)
set(LS_DOCDIR ${CMAKE_INSTALL_FULL_DATAROOTDIR}/doc/lightstream)
# The render client's built-in scene (models/bunny.glb) and the data licence note; the client's
# unit passes --data-dir here (the compiled-in default is the build tree's data/).
set(LS_SHAREDIR ${CMAKE_INSTALL_FULL_DATAROOTDIR}/lightstream)
# systemd finds system units in /usr/lib/systemd/system and /usr/local/lib/systemd/system; for
# another prefix `systemctl link` them (docs/operations.md).
set(LS_SYSTEMD_UNITDIR ${CMAKE_INSTALL_PREFIX}/lib/systemd/system CACHE PATH
    "Where the systemd units are installed")
set(LS_TMPFILESDIR ${CMAKE_INSTALL_PREFIX}/lib/tmpfiles.d)

# Configured units, also verified by the tests (tests/deploy/verify_units.sh).
set(LS_UNIT_BUILD_DIR ${CMAKE_BINARY_DIR}/deploy/systemd)
set(LS_SERVER_UNITS lightstream-serve.service lightstream-relay.service lightstream-record.service)
set(LS_CLIENT_UNITS lightstream-client.service)
foreach(unit ${LS_SERVER_UNITS} ${LS_CLIENT_UNITS})
  configure_file(${CMAKE_SOURCE_DIR}/deploy/systemd/${unit}.in ${LS_UNIT_BUILD_DIR}/${unit} @ONLY)
endforeach()
configure_file(${CMAKE_SOURCE_DIR}/deploy/systemd/lightstream-tmpfiles.conf.in
               ${LS_UNIT_BUILD_DIR}/lightstream.conf @ONLY)

# ---- the server component ----
if(TARGET lightstream-server)
  list(TRANSFORM LS_SERVER_UNITS PREPEND ${LS_UNIT_BUILD_DIR}/ OUTPUT_VARIABLE server_unit_files)
  install(FILES ${server_unit_files} DESTINATION ${LS_SYSTEMD_UNITDIR} COMPONENT server)
  install(FILES ${LS_UNIT_BUILD_DIR}/lightstream.conf DESTINATION ${LS_TMPFILESDIR}
          COMPONENT server)
  # Editable settings (dpkg conffiles), the key folder (secret keys, root only) and the folder of
  # admitted public keys.
  install(FILES ${CMAKE_SOURCE_DIR}/deploy/examples/camera-host/serve.conf
                ${CMAKE_SOURCE_DIR}/deploy/examples/relay-host/relay.conf
                ${CMAKE_SOURCE_DIR}/deploy/examples/relay-host/record.conf
          DESTINATION ${LS_CONFDIR} COMPONENT server)
  install(DIRECTORY DESTINATION ${LS_CONFDIR}/keys COMPONENT server
          DIRECTORY_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE)
  install(DIRECTORY DESTINATION ${LS_CONFDIR}/allow COMPONENT server)
  install(FILES ${CMAKE_SOURCE_DIR}/docs/operations.md DESTINATION ${LS_DOCDIR} COMPONENT server)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/deploy/examples/ DESTINATION ${LS_DOCDIR}/examples
          COMPONENT server)
endif()

# ---- the client component ----
if(TARGET lightstream-client)
  # (the binary's own rule, COMPONENT client, is in client/src/CMakeLists.txt)
  list(TRANSFORM LS_CLIENT_UNITS PREPEND ${LS_UNIT_BUILD_DIR}/ OUTPUT_VARIABLE client_unit_files)
  install(FILES ${client_unit_files} DESTINATION ${LS_SYSTEMD_UNITDIR} COMPONENT client)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/data/models DESTINATION ${LS_SHAREDIR} COMPONENT client)
  install(FILES ${CMAKE_SOURCE_DIR}/data/README.md DESTINATION ${LS_SHAREDIR} COMPONENT client)
  install(FILES ${CMAKE_SOURCE_DIR}/deploy/examples/render-node/client.conf
          DESTINATION ${LS_CONFDIR} COMPONENT client)
  install(DIRECTORY DESTINATION ${LS_CONFDIR}/keys COMPONENT client
          DIRECTORY_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE)
  install(FILES ${CMAKE_SOURCE_DIR}/docs/operations.md DESTINATION ${LS_DOCDIR}-client
          COMPONENT client)
endif()

# ---- CPack: one .deb per component ----
set(LS_PACKAGE_COMPONENTS "")
if(TARGET lightstream-server)
  list(APPEND LS_PACKAGE_COMPONENTS server)
endif()
if(TARGET lightstream-client)
  list(APPEND LS_PACKAGE_COMPONENTS client)
endif()
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME lightstream)
set(CPACK_PACKAGE_VENDOR "lightstream")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "lightstream maintainers <lightstream@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_COMPONENTS_ALL ${LS_PACKAGE_COMPONENTS})
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # <name>_<version>-<release>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_SECTION net)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "file://${LS_DOCDIR}/operations.md")
# Depends: from the linked shared libraries (dpkg-shlibdeps), plus the tools the units use.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS OFF)
set(CPACK_DEBIAN_SERVER_PACKAGE_NAME lightstream-server)
set(CPACK_DEBIAN_SERVER_DESCRIPTION
    "lightstream capture server: HDR fisheye camera -> ordered directional lights over ZeroMQ\n"
    "serve, relay, record, play and the calibration commands, with systemd units\n"
    "(lightstream-serve, lightstream-relay, lightstream-record).")
set(CPACK_DEBIAN_SERVER_PACKAGE_DEPENDS "systemd")
# bench --report draws its plots with /usr/bin/python3 and matplotlib (share/lightstream).
set(CPACK_DEBIAN_SERVER_PACKAGE_RECOMMENDS "python3-matplotlib, python3-numpy")
set(CPACK_DEBIAN_CLIENT_PACKAGE_NAME lightstream-client)
set(CPACK_DEBIAN_CLIENT_DESCRIPTION
    "lightstream render node: relights scenes from a light stream with OpenGL\n"
    "A GLFW window or headless EGL, with the lightstream-client systemd unit.")
set(CPACK_DEBIAN_CLIENT_PACKAGE_DEPENDS "systemd")
set(CPACK_COMPONENT_SERVER_DESCRIPTION "capture server, relay and recorder")
set(CPACK_COMPONENT_CLIENT_DESCRIPTION "GL render node")

# Maintainer scripts and conffiles per component (the files in /etc are the operator's).
set(LS_DEB_CONTROL ${CMAKE_BINARY_DIR}/deploy/deb)
set(ls_script_mode OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ
    WORLD_EXECUTE)
foreach(component server client)
  set(dir ${LS_DEB_CONTROL}/${component})
  if(component STREQUAL "server")
    set(conffiles "${LS_CONFDIR}/serve.conf\n${LS_CONFDIR}/relay.conf\n${LS_CONFDIR}/record.conf\n")
    set(LS_DEB_UNITS "${LS_SERVER_UNITS}")
  else()
    set(conffiles "${LS_CONFDIR}/client.conf\n")
    set(LS_DEB_UNITS "${LS_CLIENT_UNITS}")
  endif()
  string(REPLACE ";" " " LS_DEB_UNITS "${LS_DEB_UNITS}")
  file(WRITE ${dir}/conffiles "${conffiles}")
  configure_file(${CMAKE_SOURCE_DIR}/deploy/deb/postinst.in ${dir}/postinst @ONLY
                 FILE_PERMISSIONS ${ls_script_mode})
  configure_file(${CMAKE_SOURCE_DIR}/deploy/deb/prerm.in ${dir}/prerm @ONLY
                 FILE_PERMISSIONS ${ls_script_mode})
  configure_file(${CMAKE_SOURCE_DIR}/deploy/deb/postrm.in ${dir}/postrm @ONLY
                 FILE_PERMISSIONS ${ls_script_mode})
  string(TOUPPER ${component} up)
  set(CPACK_DEBIAN_${up}_PACKAGE_CONTROL_EXTRA
      "${dir}/conffiles;${dir}/postinst;${dir}/prerm;${dir}/postrm")
endforeach()
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

if(LS_PACKAGE_COMPONENTS)
  include(CPack)
  message(STATUS "packages (cmake --build build --target package): ${LS_PACKAGE_COMPONENTS}, "
                 "prefix ${CMAKE_INSTALL_PREFIX}")
endif()
