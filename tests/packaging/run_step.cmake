# Packaging tests (tests/CMakeLists.txt), one step per ctest test, run with cmake -P:
#   -DSTEP=<name> -DPREFIX=<install prefix> -DRUN=<work dir outside the source data> -DSRC=<source root>
#   -DBUILD_CLI=<build-tree f1ope_cli> -DGEN=<CMake generator>
# The installed CLI runs from RUN, where no profiles/, worlds/, maps/ exist: it must find its data
# under PREFIX/share/f1ope by itself. F1OPE_DATA_DIR is unset for every step.
cmake_minimum_required(VERSION 3.25)
unset(ENV{F1OPE_DATA_DIR})
set(CLI ${PREFIX}/bin/f1ope_cli)

function(run)
  execute_process(COMMAND ${ARGN} WORKING_DIRECTORY ${RUN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    list(JOIN ARGN " " cmd)
    message(FATAL_ERROR "failed (${rc}): ${cmd}")
  endif()
endfunction()

file(MAKE_DIRECTORY ${RUN})
foreach(d profiles worlds agents maps)
  if(EXISTS ${RUN}/${d})
    message(FATAL_ERROR "${RUN}/${d} exists: the run directory must not hold f1ope's data")
  endif()
endforeach()

if(STEP STREQUAL "dataset")
  # (c) the installed CLI builds a tiny dataset from names relative to its data directory.
  file(REMOVE_RECURSE ${RUN}/data)
  run(${CLI} dataset build --world worlds/real.yaml --map maps/lab_circuit/lab_circuit.yaml --out data --seed 0
      --scale 0.02 --quiet)
elseif(STEP STREQUAL "consumer")
  # (a) a consumer without -march reads the dataset, runs TPDWIS, an MLP step and a lidar scan, and
  # compares them with the installed CLI's estimate and scan.
  set(MAP ${PREFIX}/share/f1ope/maps/lab_circuit/lab_circuit.yaml)
  run(${CLI} estimate --method tpdwis --data data/train.h5 --eval data/eval.h5 --all-eval --reward progress
      --group-fallback nearest --out tpdwis.json)
  execute_process(COMMAND ${CLI} map scan --map maps/lab_circuit/lab_circuit.yaml --start 0 WORKING_DIRECTORY ${RUN}
                  OUTPUT_FILE ${RUN}/scan.csv RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "map scan failed (${rc})")
  endif()
  file(REMOVE_RECURSE ${RUN}/consumer_build)
  run(${CMAKE_COMMAND} -S ${SRC}/tests/cmake_consumer -B consumer_build -G ${GEN} -DCMAKE_BUILD_TYPE=Release
      -DCMAKE_CXX_FLAGS= -DCMAKE_PREFIX_PATH=${PREFIX})
  run(${CMAKE_COMMAND} --build consumer_build)
  run(consumer_build/consumer data/train.h5 data/eval.h5 ${MAP} tpdwis.json scan.csv)
elseif(STEP STREQUAL "ope_is")
  # (b) a consumer of f1ope::ope_is alone.
  file(REMOVE_RECURSE ${RUN}/ope_is_build)
  run(${CMAKE_COMMAND} -S ${SRC}/tests/cmake_consumer_ope_is -B ope_is_build -G ${GEN} -DCMAKE_BUILD_TYPE=Release
      -DCMAKE_CXX_FLAGS= -DCMAKE_PREFIX_PATH=${PREFIX})
  run(${CMAKE_COMMAND} --build ope_is_build)
  run(ope_is_build/consumer_ope_is)
elseif(STEP STREQUAL "benchmark")
  # (c) a tiny benchmark profile (the installed quick profile, IS methods only) by the installed CLI
  # from RUN reproduces the build tree's results.csv byte for byte.
  set(ARGS --profile quick --data-dir ${RUN}/data --set methods=wis,tpdwis --set rewards=progress,lifetime
      --set group_fallback=nearest --quiet)
  file(REMOVE_RECURSE ${RUN}/bm_installed ${RUN}/bm_build)
  run(${CLI} benchmark ${ARGS} --out bm_installed)
  execute_process(COMMAND ${BUILD_CLI} benchmark ${ARGS} --out ${RUN}/bm_build WORKING_DIRECTORY ${SRC}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "build-tree benchmark failed (${rc})")
  endif()
  file(READ ${RUN}/bm_installed/results.csv a)
  file(READ ${RUN}/bm_build/results.csv b)
  if(NOT a STREQUAL b)
    message(FATAL_ERROR "results.csv differ:\n--- installed\n${a}\n--- build tree\n${b}")
  endif()
  message(STATUS "results.csv identical:\n${a}")
else()
  message(FATAL_ERROR "unknown STEP '${STEP}'")
endif()
