# Google Benchmark executables: bench/<module>_benchmark.cpp -> <module>_benchmark (not run by ctest).
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cpp)
foreach(_b IN LISTS _benches)
  get_filename_component(_name ${_b} NAME_WE)
  add_executable(${_name} ${_b})
  target_link_libraries(${_name} PRIVATE f1ope::f1ope benchmark::benchmark f1ope_build_flags)
  target_include_directories(${_name} PRIVATE ${PROJECT_SOURCE_DIR}/src)  # internal headers (nn/detail/)
  target_compile_definitions(${_name} PRIVATE
    F1OPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" F1OPE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
endforeach()
