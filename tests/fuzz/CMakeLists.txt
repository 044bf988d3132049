# The JOINT_STATE input path under fuzzing (tests/fuzz/).
#
# Always: fuzz_corpus_replay runs the checked-in corpus through the fuzz
# target as a CTest test.  With CONTACT_BUILD_FUZZ=ON and clang, the libFuzzer
# binary fuzz_joint_state too; configure a separate build dir, e.g.
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCONTACT_BUILD_FUZZ=ON \
#     -DCONTACT_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
#     -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer"
#   cmake --build build-fuzz --target fuzz_joint_state -j1
#   build-fuzz/tests/fuzz/fuzz_joint_state -max_len=512 CORPUS_DIR tests/fuzz/corpus
#
# The log reader (contactd::LogReader, daemon/src/log_io.cpp) the same way:
# daemon_log_fuzz_corpus replays tests/fuzz/log_corpus through
# fuzz_log_reader.cpp's target; the libFuzzer binary is fuzz_log_reader.
# The 30-minute run (new inputs go to a scratch corpus; copy the crashes and
# any interesting finds into tests/fuzz/log_corpus as found_*):
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -G Ninja -DCONTACT_BUILD_FUZZ=ON \
#     -DCONTACT_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
#     -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer"
#   cmake --build build-fuzz --target fuzz_log_reader -j2
#   mkdir -p /tmp/log_corpus_scratch
#   build-fuzz/tests/fuzz/fuzz_log_reader -max_total_time=1800 -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
#     -artifact_prefix=/tmp/log_corpus_scratch/ /tmp/log_corpus_scratch tests/fuzz/log_corpus
# Seeds: build/tests/fuzz/replay_log_corpus --seeds tests/fuzz/log_corpus
add_executable(fuzz_corpus_replay fuzz_joint_state.cpp replay_corpus.cpp)
target_link_libraries(fuzz_corpus_replay PRIVATE contactd_testing)
target_compile_options(fuzz_corpus_replay PRIVATE ${CONTACT_WARNINGS})
target_compile_definitions(fuzz_corpus_replay PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME daemon_fuzz_corpus COMMAND fuzz_corpus_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(daemon_fuzz_corpus PROPERTIES LABELS "daemon;fuzz" TIMEOUT 300)

add_executable(replay_log_corpus fuzz_log_reader.cpp replay_log_corpus.cpp)
target_link_libraries(replay_log_corpus PRIVATE contactd_lib)
target_compile_options(replay_log_corpus PRIVATE ${CONTACT_WARNINGS})
add_test(NAME daemon_log_fuzz_corpus COMMAND replay_log_corpus ${CMAKE_CURRENT_SOURCE_DIR}/log_corpus)
set_tests_properties(daemon_log_fuzz_corpus PROPERTIES LABELS "daemon;fuzz" TIMEOUT 300)

if(CONTACT_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CONTACT_BUILD_FUZZ needs clang (CC=clang CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_executable(fuzz_joint_state fuzz_joint_state.cpp)
  target_link_libraries(fuzz_joint_state PRIVATE contactd_testing)
  target_compile_definitions(fuzz_joint_state PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(fuzz_joint_state PRIVATE -fsanitize=fuzzer,address,undefined ${CONTACT_WARNINGS})
  target_link_options(fuzz_joint_state PRIVATE -fsanitize=fuzzer,address,undefined)
  add_executable(fuzz_log_reader fuzz_log_reader.cpp)
  target_link_libraries(fuzz_log_reader PRIVATE contactd_lib)
  target_compile_options(fuzz_log_reader PRIVATE -fsanitize=fuzzer,address,undefined ${CONTACT_WARNINGS})
  target_link_options(fuzz_log_reader PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
