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
add_executable(fuzz_corpus_replay fuzz_joint_state.cpp replay_corpus.cpp)
target_link_libraries(fuzz_corpus_replay PRIVATE contactd_testing)
target_compile_options(fuzz_corpus_replay PRIVATE ${CONTACT_WARNINGS})
target_compile_definitions(fuzz_corpus_replay PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME daemon_fuzz_corpus COMMAND fuzz_corpus_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(daemon_fuzz_corpus PROPERTIES LABELS "daemon;fuzz" TIMEOUT 300)

if(CONTACT_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CONTACT_BUILD_FUZZ needs clang (CC=clang CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_executable(fuzz_joint_state fuzz_joint_state.cpp)
  target_link_libraries(fuzz_joint_state PRIVATE contactd_testing)
  target_compile_definitions(fuzz_joint_state PRIVATE CONTACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(fuzz_joint_state PRIVATE -fsanitize=fuzzer,address,undefined ${CONTACT_WARNINGS})
  target_link_options(fuzz_joint_state PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
