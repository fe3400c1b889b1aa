cmake_minimum_required(VERSION 3.25)
project(f1ope VERSION 0.1.0 LANGUAGES C CXX)

# --- Options (tests/install default ON only as the top-level project, as fmt does) ---
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(F1OPE_MASTER_PROJECT ON)
else()
  set(F1OPE_MASTER_PROJECT OFF)
endif()
option(F1OPE_BUILD_TESTS "Build the GoogleTest suite" ${F1OPE_MASTER_PROJECT})
option(F1OPE_BUILD_BENCHMARKS "Build Google Benchmark executables under bench/" ${F1OPE_MASTER_PROJECT})
option(F1OPE_INSTALL "Generate the install target and package config" ${F1OPE_MASTER_PROJECT})
option(F1OPE_NATIVE "Compile with -march=native" ON)
option(F1OPE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(F1OPE_WERROR "Treat warnings as errors" OFF)
option(F1OPE_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang; instruments the library)" OFF)
option(F1OPE_BUILD_CLI "Build the command-line tool f1ope_cli" ON)
# The Python package (python/pyproject.toml) builds this same project with only this ON.
option(F1OPE_BUILD_PYTHON "Build the Python extension module f1ope._core (nanobind, python/)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
# pip builds get no launcher from .ci/common.sh: use ccache when present, so a reinstall into the
# persistent build dir (python/pyproject.toml) and other clones share compiled objects.
if(F1OPE_BUILD_PYTHON AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(F1OPE_CCACHE_PROGRAM ccache)
  if(F1OPE_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${F1OPE_CCACHE_PROGRAM})
    set(CMAKE_C_COMPILER_LAUNCHER ${F1OPE_CCACHE_PROGRAM})
  endif()
endif()
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Warning/feature flags live on an internal interface target, never in global CMAKE_CXX_FLAGS.
add_library(f1ope_build_flags INTERFACE)
target_compile_options(f1ope_build_flags INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${F1OPE_WERROR}>:-Werror>
  $<$<BOOL:${F1OPE_NATIVE}>:-march=native>
  $<$<BOOL:${F1OPE_SANITIZE}>:-fsanitize=address,undefined -fno-omit-frame-pointer>)
# GCC 12 reports false -Wmaybe-uninitialized positives inside its own AVX-512 intrinsics headers
# ("__Y may be used uninitialized", GCC bug 105593) for every Eigen product under -march=native.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(f1ope_build_flags INTERFACE -Wno-maybe-uninitialized)
endif()
target_link_options(f1ope_build_flags INTERFACE
  $<$<BOOL:${F1OPE_SANITIZE}>:-fsanitize=address,undefined>)
if(F1OPE_FUZZ)
  # Coverage instrumentation + ASan/UBSan for every module; UB aborts (a finding, not a warning).
  target_compile_options(f1ope_build_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
endif()

include(F1opeModules)

# Modules in dependency order (lower layers never link higher ones).
f1ope_add_module(core   DEPS)
f1ope_add_module(map    DEPS core)
f1ope_add_module(sim    DEPS map)
f1ope_add_module(agents DEPS sim)
f1ope_add_module(data   DEPS agents)
f1ope_add_module(nn     DEPS core)
# The importance-sampling estimators over a trajectory batch (arrays only): usable alone,
# f1ope::ope_is needs Eigen (and OpenMP through core) but none of OpenCV, yaml-cpp, HDF5.
set(F1OPE_OPE_IS_SOURCES ope/is_estimators.cpp ope/is_evaluation.cpp ope/trajectory_batch.cpp
  ope/start_groups.cpp)
f1ope_add_module(ope_is DEPS core SOURCES ${F1OPE_OPE_IS_SOURCES})
f1ope_add_module(ope    DEPS data nn ope_is EXCLUDE ${F1OPE_OPE_IS_SOURCES})
f1ope_add_module(eval   DEPS ope)

target_link_libraries(f1ope_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
# Provenance (core/provenance.hpp): version, commit and per-part source hashes, regenerated on
# every build (the file is rewritten only when its content changes).
set(F1OPE_PROVENANCE_CPP ${PROJECT_BINARY_DIR}/generated/provenance_data.cpp)
string(TOUPPER "${CMAKE_BUILD_TYPE}" _f1ope_bt)
set(_f1ope_flags "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_f1ope_bt}}")
if(F1OPE_NATIVE)
  string(APPEND _f1ope_flags " -march=native")
endif()
if(F1OPE_SANITIZE)
  string(APPEND _f1ope_flags " -fsanitize=address,undefined")
endif()
string(STRIP "${_f1ope_flags}" _f1ope_flags)
set(F1OPE_PROVENANCE_CMD ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${F1OPE_PROVENANCE_CPP}
  -DVERSION=${PROJECT_VERSION} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
  "-DCOMPILER=${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}" "-DFLAGS=${_f1ope_flags}"
  -P ${PROJECT_SOURCE_DIR}/cmake/F1opeProvenance.cmake)
execute_process(COMMAND ${F1OPE_PROVENANCE_CMD})
add_custom_target(f1ope_provenance COMMAND ${F1OPE_PROVENANCE_CMD} BYPRODUCTS ${F1OPE_PROVENANCE_CPP} VERBATIM)
add_dependencies(f1ope_core f1ope_provenance)
target_sources(f1ope_core PRIVATE ${F1OPE_PROVENANCE_CPP})
target_link_libraries(f1ope_map PRIVATE opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp)
target_link_libraries(f1ope_sim PRIVATE yaml-cpp)
target_link_libraries(f1ope_agents PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
target_link_libraries(f1ope_data PRIVATE HDF5::HDF5 nlohmann_json::nlohmann_json)
target_link_libraries(f1ope_eval PRIVATE opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json yaml-cpp)
# Eigen's heap and static alignment fixed for library and consumers alike, whatever -march either
# is compiled with (Eigen derives them from the instruction set otherwise: a library built with
# AVX and a consumer without disagreed on how Eigen's heap blocks are allocated and freed). 64
# bytes suit every x86 vector width, so Eigen's reductions never start at an address-dependent
# offset.
target_compile_definitions(f1ope_core PUBLIC EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=64)

# The umbrella target users link: f1ope::f1ope.
add_library(f1ope INTERFACE)
add_library(f1ope::f1ope ALIAS f1ope)
target_link_libraries(f1ope INTERFACE f1ope_eval)

if(F1OPE_BUILD_CLI)
  add_subdirectory(apps)
endif()
if(F1OPE_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(F1OPE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(F1OPE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(F1OPE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Data files (profiles, worlds, agents, bundled maps): installed under share/f1ope; the build tree
# links them at <build>/share/f1ope, so the CLI finds them beside itself either way
# (core/data_dir.hpp: $F1OPE_DATA_DIR, <bin>/../share/f1ope, <bin>/share/f1ope).
set(F1OPE_DATA_SUBDIRS profiles worlds agents maps)
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/share/f1ope)
foreach(_d IN LISTS F1OPE_DATA_SUBDIRS)
  if(NOT EXISTS ${PROJECT_BINARY_DIR}/share/f1ope/${_d})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${_d} ${PROJECT_BINARY_DIR}/share/f1ope/${_d} SYMBOLIC)
  endif()
endforeach()

if(F1OPE_INSTALL)
  include(CMakePackageConfigHelpers)
  set(F1OPE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/f1ope)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  # Two export sets: the light components (core, ope_is: Eigen + OpenMP only) and the rest, so
  # find_package(f1ope COMPONENTS ope_is) looks for nothing else (cmake/f1opeConfig.cmake.in).
  install(TARGETS f1ope_core f1ope_ope_is EXPORT f1opeLightTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(_full ${F1OPE_MODULE_TARGETS})
  list(REMOVE_ITEM _full f1ope_core f1ope_ope_is)
  install(TARGETS f1ope ${_full} EXPORT f1opeTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  if(F1OPE_BUILD_CLI)
    install(TARGETS f1ope_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
  install(DIRECTORY ${F1OPE_DATA_SUBDIRS} DESTINATION ${CMAKE_INSTALL_DATADIR}/f1ope)
  install(EXPORT f1opeLightTargets NAMESPACE f1ope:: DESTINATION ${F1OPE_CMAKE_DIR})
  install(EXPORT f1opeTargets NAMESPACE f1ope:: DESTINATION ${F1OPE_CMAKE_DIR})
  configure_package_config_file(cmake/f1opeConfig.cmake.in
    ${PROJECT_BINARY_DIR}/f1opeConfig.cmake INSTALL_DESTINATION ${F1OPE_CMAKE_DIR})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/f1opeConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/f1opeConfig.cmake ${PROJECT_BINARY_DIR}/f1opeConfigVersion.cmake
          DESTINATION ${F1OPE_CMAKE_DIR})
endif()
