# f1ope_cli: one .cpp per subcommand group under f1ope_cli/, each registering itself with the
# command registry (command_registry.hpp). The CLI is a thin layer over library calls.
file(GLOB _cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/f1ope_cli/*.cpp)
add_executable(f1ope_cli ${_cli_srcs})
target_link_libraries(f1ope_cli PRIVATE f1ope::f1ope CLI11::CLI11 nlohmann_json::nlohmann_json
  yaml-cpp f1ope_build_flags)
set_target_properties(f1ope_cli PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
