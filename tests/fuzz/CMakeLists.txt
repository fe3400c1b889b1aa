# libFuzzer harnesses (F1OPE_FUZZ=ON, clang only): one executable per input format, linked with
# -fsanitize=fuzzer,address,undefined against the library modules built with
# -fsanitize=fuzzer-no-link,address,undefined. Seed corpora: tests/scripts/make_fuzz_corpus.sh;
# CI: .ci/fuzz.sh. See tests/fuzz/README.md.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "F1OPE_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

function(f1ope_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS;SOURCES" ${ARGN})
  add_executable(${name} ${name}.cpp ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} f1ope_build_flags)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set(F1OPE_FUZZERS ${F1OPE_FUZZERS} ${name} PARENT_SCOPE)
endfunction()

f1ope_fuzzer(fuzz_map_loader LIBS f1ope_map)
f1ope_fuzzer(fuzz_csv_track LIBS f1ope_map)
f1ope_fuzzer(fuzz_world_yaml LIBS f1ope_sim)
f1ope_fuzzer(fuzz_agent_yaml LIBS f1ope_agents)
f1ope_fuzzer(fuzz_dataset_h5 LIBS f1ope_data ${HDF5_C_LIBRARIES})
target_include_directories(fuzz_dataset_h5 PRIVATE ${HDF5_INCLUDE_DIRS})
f1ope_fuzzer(fuzz_model_file LIBS f1ope_nn)
# The job cache and the estimates reader without the rest of the eval module (which would pull
# in every estimator): their two sources are compiled into the harness (f1ope_data: the ground-truth gamma check).
f1ope_fuzzer(fuzz_job_cache LIBS f1ope_data nlohmann_json::nlohmann_json
  SOURCES ${PROJECT_SOURCE_DIR}/src/eval/job_cache.cpp ${PROJECT_SOURCE_DIR}/src/eval/metrics.cpp)

# Writes the binary seeds (model, checkpoint, job-cache entry, HDF5 dataset); a plain program.
add_executable(fuzz_seed_writer seed_writer.cpp ${PROJECT_SOURCE_DIR}/src/eval/job_cache.cpp
  ${PROJECT_SOURCE_DIR}/src/eval/metrics.cpp)
target_include_directories(fuzz_seed_writer PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(fuzz_seed_writer PRIVATE f1ope_data f1ope_nn nlohmann_json::nlohmann_json f1ope_build_flags)
target_link_options(fuzz_seed_writer PRIVATE -fsanitize=address,undefined)

add_custom_target(fuzzers DEPENDS ${F1OPE_FUZZERS} fuzz_seed_writer)
