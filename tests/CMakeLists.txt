# One GoogleTest executable per unit: tests/<module>/<unit>_test.cpp -> <module>_<unit>_test,
# linked against f1ope_<module> (which brings its lower layers) and the test support library.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(f1ope_test_util STATIC support/test_util.cpp)
target_include_directories(f1ope_test_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(f1ope_test_util PUBLIC f1ope_core GTest::gtest f1ope_build_flags)
target_compile_definitions(f1ope_test_util PUBLIC
  F1OPE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  F1OPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  F1OPE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  F1OPE_CLI_PATH="$<TARGET_FILE:f1ope_cli>")

file(GLOB_RECURSE _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(_t IN LISTS _tests)
  file(RELATIVE_PATH _rel ${CMAKE_CURRENT_SOURCE_DIR} ${_t})
  string(REGEX MATCH "^[^/]+" _module ${_rel})
  string(REGEX REPLACE "\\.cpp$" "" _name ${_rel})
  string(REPLACE "/" "_" _name ${_name})
  set(_lib f1ope_${_module})
  if(_module STREQUAL "cli" OR _module STREQUAL "support")
    set(_lib f1ope)
  endif()
  add_executable(${_name} ${_t})
  target_link_libraries(${_name} PRIVATE ${_lib} f1ope_test_util GTest::gtest_main
    nlohmann_json::nlohmann_json)
  if(_module STREQUAL "cli")
    add_dependencies(${_name} f1ope_cli)
  endif()
  # Suites named *BadInput* (corrupt, hostile or out-of-range inputs) carry the label bad_input
  # instead of their module's, so the sanitizer job runs exactly them: ctest -L bad_input.
  gtest_discover_tests(${_name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-*BadInput*"
    PROPERTIES LABELS ${_module} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  gtest_discover_tests(${_name} DISCOVERY_TIMEOUT 60 TEST_FILTER "*BadInput*"
    PROPERTIES LABELS bad_input WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# Packaging test: install into a temp prefix, then build a tiny consumer with find_package.
if(F1OPE_INSTALL)
  add_test(NAME packaging.install
    COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${PROJECT_BINARY_DIR}/test_install)
  add_test(NAME packaging.consumer
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
      ${CMAKE_CURRENT_SOURCE_DIR}/cmake_consumer ${PROJECT_BINARY_DIR}/cmake_consumer_build
      --build-generator Ninja
      --build-options -DCMAKE_PREFIX_PATH=${PROJECT_BINARY_DIR}/test_install
      --test-command consumer)
  set_tests_properties(packaging.install PROPERTIES FIXTURES_SETUP f1ope_installed LABELS packaging)
  set_tests_properties(packaging.consumer PROPERTIES FIXTURES_REQUIRED f1ope_installed LABELS packaging)
endif()
