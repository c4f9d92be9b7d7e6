# Fuzzing the wire decoder with libFuzzer (clang-14). Only with -DLS_FUZZ=ON and clang: the whole
# build directory is clang, and ls_core, ls_proto and ls_wire are instrumented for coverage and
# built with AddressSanitizer and UBSan (protobuf itself is the system library).
#
# Run the real fuzzer (one core, about 1 000 000 runs in a few minutes):
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DLS_FUZZ=ON \
#         -DLS_BUILD_SERVER=OFF -DLS_BUILD_TESTS=OFF -DLS_BUILD_BENCH=OFF
#   cmake --build build-fuzz --target decode_fuzzer make_seed_corpus -j2
#   build-fuzz/bin/make_seed_corpus fuzz/corpus          # rewrites the committed seeds
#   mkdir -p build-fuzz/corpus
#   build-fuzz/bin/decode_fuzzer -runs=1000000 -max_len=4096 build-fuzz/corpus fuzz/corpus
# New inputs go to build-fuzz/corpus (the first directory); crashes to ./crash-<sha1>, which
# replays with `build-fuzz/bin/decode_fuzzer crash-<sha1>`.
# CI does not need clang: tests/wire/decode_replay_test.cpp replays fuzz/corpus plus 100 000
# mutations through decodeLayer under any compiler.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "LS_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++-14)")
endif()
if(NOT TARGET ls_wire)
  message(FATAL_ERROR "LS_FUZZ needs ls_wire (LS_BUILD_NETWORK=ON)")
endif()

set(LS_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                       -fno-omit-frame-pointer)
foreach(lib ls_core ls_proto ls_wire)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${LS_FUZZ_SANITIZERS})
endforeach()

add_executable(decode_fuzzer decode_fuzzer.cpp)
target_link_libraries(decode_fuzzer PRIVATE ls_wire ls_warnings)
target_compile_options(decode_fuzzer PRIVATE -fsanitize=fuzzer ${LS_FUZZ_SANITIZERS})
target_link_options(decode_fuzzer PRIVATE -fsanitize=fuzzer ${LS_FUZZ_SANITIZERS})

add_executable(make_seed_corpus make_seed_corpus.cpp)
target_link_libraries(make_seed_corpus PRIVATE ls_wire ls_warnings)
target_compile_options(make_seed_corpus PRIVATE ${LS_FUZZ_SANITIZERS})
target_link_options(make_seed_corpus PRIVATE ${LS_FUZZ_SANITIZERS})
