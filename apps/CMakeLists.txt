# f1ope_cli: one .cpp per subcommand group under f1ope_cli/, each registering itself with the
# command registry (command_registry.hpp). The CLI is a thin layer over library calls. The
# subcommands are an object library so that a test can link them with methods of its own
# (tests/cli/toy_method_test.cpp registers a method and drives the commands in-process).
file(GLOB _cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/f1ope_cli/*.cpp)
list(REMOVE_ITEM _cli_srcs ${CMAKE_CURRENT_SOURCE_DIR}/f1ope_cli/main.cpp)
add_library(f1ope_cli_commands OBJECT ${_cli_srcs})
target_link_libraries(f1ope_cli_commands PUBLIC f1ope::f1ope CLI11::CLI11 nlohmann_json::nlohmann_json
  yaml-cpp f1ope_build_flags)
target_include_directories(f1ope_cli_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/f1ope_cli)
add_executable(f1ope_cli f1ope_cli/main.cpp)
target_link_libraries(f1ope_cli PRIVATE f1ope_cli_commands)
set_target_properties(f1ope_cli PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
