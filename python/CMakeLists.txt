# The extension module f1ope._core: nanobind bindings over the f1ope libraries, one source per
# library module (src/<module>.cpp). Built by `pip install ./python` (scikit-build-core, see
# pyproject.toml), which configures the top-level project with F1OPE_BUILD_PYTHON=ON and tests,
# benchmarks and the CLI off.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
if(NOT nanobind_DIR)
  # Outside scikit-build-core (a plain CMake build in a venv): ask the interpreter where nanobind is.
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
endif()
find_package(nanobind CONFIG REQUIRED)

file(GLOB _py_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NOMINSIZE: the bindings convert arrays in loops; keep them at the project's -O level.
nanobind_add_module(_core NB_STATIC NOMINSIZE ${_py_srcs})
target_link_libraries(_core PRIVATE f1ope::f1ope f1ope_build_flags)
target_compile_definitions(_core PRIVATE F1OPE_PYTHON_MODULE_VERSION="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION f1ope COMPONENT python)
# The bundled data files, so `f1ope.World("worlds/real.yaml", ...)` works outside the source tree.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/worlds ${PROJECT_SOURCE_DIR}/agents ${PROJECT_SOURCE_DIR}/profiles
                  ${PROJECT_SOURCE_DIR}/maps DESTINATION f1ope/share COMPONENT python)
