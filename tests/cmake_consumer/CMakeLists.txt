# A downstream project built against the INSTALLED f1ope (find_package) with no -march or other ISA
# flag: the libraries must export nothing that depends on the build machine, and Eigen's
# alignment must agree between library and consumer (packaging tests, tests/CMakeLists.txt).
cmake_minimum_required(VERSION 3.25)
project(f1ope_consumer LANGUAGES CXX)
if(CMAKE_CXX_FLAGS MATCHES "-m(arch|avx|fma|sse)")
  message(FATAL_ERROR "this consumer must be built without ISA flags (CMAKE_CXX_FLAGS='${CMAKE_CXX_FLAGS}')")
endif()
find_package(f1ope CONFIG REQUIRED)
foreach(_t core map sim agents data nn ope_is ope eval f1ope)
  get_target_property(_opts f1ope::${_t} INTERFACE_COMPILE_OPTIONS)
  if(_opts MATCHES "march|-mavx|-mfma")
    message(FATAL_ERROR "f1ope::${_t} exports ISA flags: ${_opts}")
  endif()
endforeach()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE f1ope::f1ope)
