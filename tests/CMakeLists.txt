# One test executable per *_test.cpp, mirroring the code: tests/core/x_test.cpp tests
# common/core/src/x.cpp. Tests find bundled data through LS_DATA_DIR.
find_package(GTest REQUIRED)
include(GoogleTest)

# Python code generated from proto/ for the independent Python subscriber (tests/python).
if(TARGET ls_proto)
  set(py_out ${CMAKE_BINARY_DIR}/python/lightstream/v1/lightstream_pb2.py)
  add_custom_command(OUTPUT ${py_out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/python
    COMMAND ${Protobuf_PROTOC_EXECUTABLE} --python_out=${CMAKE_BINARY_DIR}/python
            -I ${CMAKE_SOURCE_DIR}/proto ${CMAKE_SOURCE_DIR}/proto/lightstream/v1/lightstream.proto
    DEPENDS ${CMAKE_SOURCE_DIR}/proto/lightstream/v1/lightstream.proto
    COMMENT "protoc --python_out (independent Python subscriber)")
  add_custom_target(ls_proto_python ALL DEPENDS ${py_out})
endif()

# Labels and timeouts. Every test carries one speed label, fast (a test case well under 10 s
# on the CI box) or slow, plus network when it opens sockets (loopback only) and gl when it needs
# a GL context; `ctest -L fast` is the quick loop, `ctest -LE slow` everything but the slow
# tests. A label set applies to all the cases of one executable (gtest_discover_tests), and the
# TIMEOUT to each case (each runs as its own process): the fast ones get 60 s, the slow ones
# 300 s, about 10x their time on an idle 2-core box so that a loaded `ctest -j` run never hits
# them while a hang still ends.
# Default per folder; executables that differ from their folder are listed below.
set(ls_labels_core fast)
set(ls_labels_wire fast)
set(ls_labels_io fast)
set(ls_labels_lightjson fast)
set(ls_labels_capture fast)
set(ls_labels_aravis fast network)
set(ls_labels_net fast network)
set(ls_labels_cli fast)
set(ls_labels_stream fast network)
set(ls_labels_sysd fast)
# Measured (ctest --test-dir build -j2, 2 cores shared): executables with a case over ~10 s.
set(ls_labels_aravis_aravis_source_test slow network)           # packet loss 21 s, stays away 12 s
set(ls_labels_capture_fisheye_calibration_test slow)            # Kannala-Brandt recovery 11 s
set(ls_labels_cli_sample_cli_test slow)                         # every method and pattern 11 s
set(ls_labels_cli_stream_cli_test slow network)                 # CURVE admission 14 s
set(ls_labels_cli_restart_cli_test fast network)                # two servers, a relay, 4 s
set(ls_labels_cli_contract_cli_test fast network)                # every command's bad input, 6 s
set(ls_labels_cli_one_path_cli_test fast network)               # serve + listen, 3 s
set(ls_labels_cli_sysd_cli_test fast network)                   # serve, relay, record under a fake manager, 13 s
# GL tests (headless EGL, llvmpipe on the CI box): gl plus a speed label; the reference and
# linearity tests render many frames of 1024 lights.
set(ls_labels_render fast gl)
set(ls_labels_render_tonemap_test fast)
set(ls_labels_render_shadow_cache_test fast)  # no GL: the cache's bookkeeping
# The render client (tests/client): the budget controller needs no GL; the command-line tests
# run lightstream-server serve and lightstream-client --headless (EGL, llvmpipe) on loopback.
set(ls_labels_client fast gl network)
set(ls_labels_client_budget_controller_test fast)
set(ls_labels_client_stats_test fast)
# serve's synthetic camera takes seconds to start, twice in the vanish test: 300 s, not 60.
set(ls_labels_client_stream_cli_test gl network slow)
# Measured under load (2 cores, load 15): cases of 10-13 s, each renders frames of 2048 lights
# or 144 shadow maps; about 2-3 s on an idle box.
set(ls_labels_render_linearity_test slow gl)
set(ls_labels_render_acceleration_test slow gl)
# 1944 lights with 1944 shadow maps, the full computation and the default: about 10 s a frame.
set(ls_labels_render_glossy_bound_test slow gl)
set(ls_timeout_fast 60)
set(ls_timeout_slow 300)

function(ls_add_tests folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(src ${sources})
    get_filename_component(name ${src} NAME_WE)
    set(target ${folder}_${name})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE ${ARGN} ls_warnings GTest::gtest GTest::gtest_main)
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${target} PRIVATE LS_DATA_DIR="${LS_DATA_DIR}"
                               LS_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                               LS_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                               LS_PY_PROTO_DIR="${CMAKE_BINARY_DIR}/python")
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    # One target per folder builds its tests only (deploy/test.sh's sanitizer build: the maths
    # core and the GL tests, not the whole tree): `cmake --build build --target tests-render`.
    if(NOT TARGET tests-${folder})
      add_custom_target(tests-${folder})
    endif()
    add_dependencies(tests-${folder} ${target})
    if(DEFINED ls_labels_${target})
      set(labels ${ls_labels_${target}})
    else()
      set(labels ${ls_labels_${folder}})
    endif()
    if("slow" IN_LIST labels)
      set(timeout ${ls_timeout_slow})
    else()
      set(timeout ${ls_timeout_fast})
    endif()
    # A list cannot pass through gtest_discover_tests' PROPERTIES (its ';' splits it), so the
    # labels are set by a script that ctest runs after the discovered tests are added.
    gtest_discover_tests(${target} TEST_PREFIX "${folder}." DISCOVERY_TIMEOUT 60
                         TEST_LIST ${target}_TESTS PROPERTIES TIMEOUT ${timeout})
    # The GigE Vision tests run fake cameras on 127.0.0.1's GVCP port and discovery finds every
    # camera there: the aravis tests take one lock, so they never see each other's cameras.
    set(lock "")
    if(folder STREQUAL "aravis")
      set(lock " RESOURCE_LOCK aravis-cameras")
    endif()
    # Mesa leaks at exit: LeakSanitizer would fail every GL test under ASan.
    if("gl" IN_LIST labels)
      string(APPEND lock " ENVIRONMENT ASAN_OPTIONS=detect_leaks=0")
    endif()
    set(script ${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake)
    file(WRITE ${script} "if(${target}_TESTS)\n  set_tests_properties(\${${target}_TESTS} "
                         "PROPERTIES LABELS \"${labels}\"${lock})\nendif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
  endforeach()
endfunction()

ls_add_tests(core ls_core)
# JSON light lists (common/lightjson): no OpenCV, so in every build, the client-only one too.
find_package(nlohmann_json 3 REQUIRED)
ls_add_tests(lightjson ls_lightjson nlohmann_json::nlohmann_json)
# sd_notify (common/sysd) against a fake service manager; the commands' own notifications are
# tested in cli/sysd_cli_test.cpp.
ls_add_tests(sysd ls_sysd)
if(LS_HAVE_LIBSYSTEMD)
  target_compile_definitions(sysd_notifier_test PRIVATE LS_HAVE_LIBSYSTEMD_TEST=1)
endif()
if(TARGET ls_render)
  ls_add_tests(render ls_render)
endif()

# Link hygiene: liquid-dsp is private to ls_core, the generated protobuf code to ls_wire, ZeroMQ
# would be private to ls_net (not yet: ls/net/context.h exposes it), so their public headers
# must not include them (tests/hygiene/public_headers.cmake).
function(ls_add_header_check name dir forbidden)
  add_test(NAME hygiene.${name}
           COMMAND ${CMAKE_COMMAND} -DHEADERS_DIR=${dir} "-DFORBIDDEN=${forbidden}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/hygiene/public_headers.cmake)
  set_tests_properties(hygiene.${name} PROPERTIES LABELS fast TIMEOUT 60)
endfunction()
ls_add_header_check(core_headers_without_liquid ${CMAKE_SOURCE_DIR}/common/core/include
                    "liquid")
ls_add_header_check(wire_headers_without_protobuf ${CMAKE_SOURCE_DIR}/common/wire/include
                    "\\.pb\\.h|google/protobuf")
if(TARGET ls_wire)
  ls_add_tests(wire ls_wire)
  # frame_test decodes with the generated messages directly (an independent path) and
  # receiver_hardening_test crafts hostile messages with them: they need the protobuf code that
  # ls_wire keeps private.
  target_link_libraries(wire_frame_test PRIVATE ls_proto)
  target_link_libraries(wire_receiver_hardening_test PRIVATE ls_proto)
  target_link_libraries(wire_level_test PRIVATE ls_proto)
  target_link_libraries(wire_environment_receiver_test PRIVATE ls_proto)  # hostile backdrops
endif()
if(TARGET ls_net)
  ls_add_tests(net ls_net ls_net_internal)
endif()
if(TARGET ls_record)
  # MCAP writer/reader; the independent reader (tests/js, node) is compared in js_reader_test.
  ls_add_tests(record ls_record nlohmann_json::nlohmann_json)
endif()
if(LS_BUILD_SERVER)
  ls_add_tests(io ls_io)
  target_link_libraries(io_environment_maps_test PRIVATE ls_wire)  # the bundled maps' backdrops
  # Command-line tests run the built executables; they write their inputs with OpenCV.
  find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
  ls_add_tests(capture ls_capture ${OpenCV_LIBS})
  if(LS_HAVE_ARAVIS)
    ls_add_tests(aravis ls_capture ${OpenCV_LIBS})
  endif()
  if(TARGET ls_stream)
    ls_add_tests(stream ls_stream ls_net ${OpenCV_LIBS})
  endif()
  if(TARGET ls_record)
    ls_add_tests(cli ls_io ls_record ${OpenCV_LIBS})
  else()
    ls_add_tests(cli ls_io ${OpenCV_LIBS})
  endif()
  if(LS_HAVE_LIBSYSTEMD)
    target_compile_definitions(cli_sysd_cli_test PRIVATE LS_HAVE_LIBSYSTEMD_TEST=1)
  endif()
  if(TARGET lightstream-client)
    add_dependencies(cli_sysd_cli_test lightstream-client)  # its notifications are tested too
  endif()
  file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_test.cpp)
  foreach(src ${cli_tests})
    get_filename_component(name ${src} NAME_WE)
    add_dependencies(cli_${name} lightstream-server)
  endforeach()
endif()

# bench --report (issue 13): the quick preset writes report.html and report.md, every plot they
# reference is a non-empty PNG, and the numerical extremes never let a non-finite value out
# (tests/report/check_report.py; Debian's python3-matplotlib under /usr/bin/python3). The render
# plot is drawn from render_bench_sample.csv, a real render_bench run in its CSV format.
if(LS_BUILD_SERVER)
  add_test(NAME report.quick
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report/check_report.py
                   $<TARGET_FILE:lightstream-server> ${CMAKE_CURRENT_BINARY_DIR}/report-quick
                   ${CMAKE_CURRENT_SOURCE_DIR}/report/render_bench_sample.csv)
  set_tests_properties(report.quick PROPERTIES LABELS slow TIMEOUT 300)  # ~12 s CPU
endif()

# Deployment (deploy/systemd, cmake/Packaging.cmake): every unit passes `systemd-analyze verify`
# and its sandbox rating; the .deb packages build (cpack), extract (dpkg-deb -x) and run. The
# client's unit and package are checked against the real client once its target exists.
if(TARGET lightstream-server)
  add_test(NAME deploy.systemd_units_verify
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/verify_units.sh
                   ${CMAKE_BINARY_DIR}/deploy/systemd ${CMAKE_BINARY_DIR}/bin
                   $<TARGET_EXISTS:lightstream-client>)
  set_tests_properties(deploy.systemd_units_verify PROPERTIES LABELS fast TIMEOUT 60)
  add_test(NAME deploy.packages
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/package_test.sh ${CMAKE_BINARY_DIR}
                   $<TARGET_EXISTS:lightstream-client>)
  set_tests_properties(deploy.packages PROPERTIES LABELS slow TIMEOUT 300)
  # The main job, shortened (deploy/demo.sh on free ports): its summary passes the check. It
  # renders with the client when the build has one, with listen nodes otherwise.
  add_test(NAME deploy.demo_short
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/demo_test.sh ${CMAKE_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR}/demo-test)
  set_tests_properties(deploy.demo_short PROPERTIES LABELS "slow;network" TIMEOUT 300
                       RESOURCE_LOCK lightstream-demo)
endif()
# docs/usage.md's option table is the programs' own --help (tools/docs/option_table.py): an
# option added, renamed or re-described without the table fails here.
if(TARGET lightstream-server AND TARGET lightstream-client AND NOT LS_SANITIZE)  # the release build
  add_test(NAME hygiene.option_table
           COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/docs/option_table.py
                   ${CMAKE_BINARY_DIR}/bin --check ${CMAKE_SOURCE_DIR}/docs/usage.md)
  set_tests_properties(hygiene.option_table PROPERTIES LABELS fast TIMEOUT 120)
endif()
# The demo's report and check (tools/demo/demo_report.py) on a made-up demo folder.
add_test(NAME deploy.demo_report
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy/demo_report_test.py
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(deploy.demo_report PROPERTIES LABELS fast TIMEOUT 60)
# The render client's tests: the application library, and the command line run against the
# server's serve (both executables are built first).
# LS_TEST_SERVER_BIN_DIR: the client's command-line tests run `lightstream-server serve` from
# there instead of this build's (deploy/test.sh: the sanitizer build tests the client and takes
# the release build's server, so it need not build the server's ~60 files under ASan).
set(LS_TEST_SERVER_BIN_DIR "" CACHE PATH
    "Folder with the lightstream-server the client's tests run (empty: this build's bin/)")
if(TARGET ls_client)
  # No ls_io here: the client's tests build and run in a client-only build (-DLS_BUILD_SERVER=OFF;
  # images are read back with ls_render's readers); the ones that need lightstream-server skip,
  # saying why, when LS_SERVER_BIN_DIR has none.
  ls_add_tests(client ls_client ls_lightjson ls_net ls_wire)
  # Only in the sanitizer build (-O2 -fsanitize=address,undefined) GCC 12 reports
  # -Wmaybe-uninitialized inside libstdc++'s <regex> (its std::function moves), which the
  # command-line tests use: libstdc++'s code, not ours. Release builds keep the warning.
  if(LS_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    file(GLOB client_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/client/*_test.cpp)
    foreach(src ${client_tests})
      get_filename_component(name ${src} NAME_WE)
      target_compile_options(client_${name} PRIVATE -Wno-maybe-uninitialized)
    endforeach()
  endif()
  file(GLOB client_cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/client/*_cli_test.cpp)
  foreach(src ${client_cli_tests})
    get_filename_component(name ${src} NAME_WE)
    add_dependencies(client_${name} lightstream-client)
    if(LS_TEST_SERVER_BIN_DIR)
      target_compile_definitions(client_${name} PRIVATE LS_SERVER_BIN_DIR="${LS_TEST_SERVER_BIN_DIR}")
    else()
      target_compile_definitions(client_${name} PRIVATE LS_SERVER_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
      if(TARGET lightstream-server)
        add_dependencies(client_${name} lightstream-server)
      endif()
    endif()
  endforeach()
endif()
# The render client links no OpenCV (issue 23: a client-only build needs none), checked twice:
# - its link graph as CMake has it (every target lightstream-client links, transitively) names
#   neither ls_io nor an OpenCV library: this fails even where the linker's --as-needed would
#   drop an unused libopencv from the executable;
# - ldd of the executable, every library it loads, has no libopencv
#   (tests/hygiene/no_library.cmake).
function(ls_link_closure target out)
  set(seen "")
  set(all "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(t IN_LIST seen OR NOT TARGET ${t})
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(imported ${t} IMPORTED)
    get_target_property(type ${t} TYPE)
    set(libs "")
    if(NOT imported AND NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(libs ${t} LINK_LIBRARIES)
    endif()
    get_target_property(ilibs ${t} INTERFACE_LINK_LIBRARIES)
    foreach(l ${libs} ${ilibs})
      if(l MATCHES "NOTFOUND$")
        continue()
      endif()
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" l "${l}")
      if(NOT l MATCHES "^\\$<")
        list(APPEND todo ${l})
        list(APPEND all ${l})
      endif()
    endforeach()
  endwhile()
  list(REMOVE_DUPLICATES all)
  set(${out} ${all} PARENT_SCOPE)
endfunction()
if(TARGET lightstream-client)
  ls_link_closure(lightstream-client client_links)
  set(client_opencv "")
  foreach(l ${client_links})
    if(l MATCHES "^(ls_io|opencv_.*)$" OR l MATCHES "libopencv")
      list(APPEND client_opencv ${l})
    endif()
  endforeach()
  list(LENGTH client_links n)
  add_test(NAME hygiene.client_link_graph_without_opencv
           COMMAND ${CMAKE_COMMAND} -E echo
                   "lightstream-client links ${n} libraries; OpenCV among them: [${client_opencv}]")
  set_tests_properties(hygiene.client_link_graph_without_opencv PROPERTIES
                       LABELS "fast;hygiene" TIMEOUT 60 FAIL_REGULAR_EXPRESSION "among them: \\[.+\\]")
  add_test(NAME hygiene.client_links_no_opencv
           COMMAND ${CMAKE_COMMAND} -DBINARY=$<TARGET_FILE:lightstream-client>
                   "-DFORBIDDEN=libopencv" -P ${CMAKE_CURRENT_SOURCE_DIR}/hygiene/no_library.cmake)
  set_tests_properties(hygiene.client_links_no_opencv PROPERTIES LABELS "fast;hygiene" TIMEOUT 60)
endif()
