// Library errors as Python exceptions: every f1ope::Error ("[f1ope.<id>] <message>") raises the
// matching class of f1ope.errors (Error, IoError, ConfigError, ShapeError, EstimationError) with
// its id (e.g. "data.E111") in `.id`. The classes are Python-defined and handed over once by the
// package's __init__ (_set_error_classes); before that, RuntimeError carries the message.
#include <Python.h>
#include <nanobind/stl/string.h>

#include <exception>
#include <string>

#include "common.hpp"

namespace f1ope::python {
namespace {

struct ErrorClasses {
  nb::object base, io, config, shape, estimation;
};
ErrorClasses& classes() {
  static ErrorClasses* c = new ErrorClasses();  // leaked on purpose: outlives interpreter teardown order
  return *c;
}

/// Splits "[f1ope.<id>] <text>" into (<id>, <text>); (empty, whole) otherwise.
std::pair<std::string, std::string> split_id(const std::string& what) {
  const std::string prefix = "[f1ope.";
  if (what.compare(0, prefix.size(), prefix) == 0) {
    const auto close = what.find(']');
    if (close != std::string::npos) {
      std::string text = what.substr(close + 1);
      if (!text.empty() && text.front() == ' ') text.erase(0, 1);
      return {what.substr(prefix.size(), close - prefix.size()), text};
    }
  }
  return {std::string(), what};
}

void raise(const nb::object& cls, const std::string& what) {
  if (!cls.is_valid()) {
    PyErr_SetString(PyExc_RuntimeError, what.c_str());
    return;
  }
  const auto [id, text] = split_id(what);
  try {
    nb::object instance = cls(id, text, what);
    PyErr_SetObject(cls.ptr(), instance.ptr());
  } catch (nb::python_error& e) {
    e.restore();
  }
}

}  // namespace

void bind_errors(nb::module_& m) {
  m.def(
      "_set_error_classes",
      [](nb::object base, nb::object io, nb::object config, nb::object shape, nb::object estimation) {
        classes() = ErrorClasses{base, io, config, shape, estimation};
      },
      "Called once by f1ope/__init__.py with the exception classes of f1ope.errors.");
  m.def(
      "_raise_test_error",
      [](const std::string& kind, const std::string& id, const std::string& text) {
        if (kind == "io") F1OPE_THROW(IoError, id.c_str(), text);
        if (kind == "config") F1OPE_THROW(ConfigError, id.c_str(), text);
        if (kind == "shape") F1OPE_THROW(ShapeError, id.c_str(), text);
        if (kind == "estimation") F1OPE_THROW(EstimationError, id.c_str(), text);
        F1OPE_THROW(Error, id.c_str(), text);
      },
      "Throws a C++ f1ope error of a kind (tests of the translation).");
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const IoError& e) {
      raise(classes().io, e.what());
    } catch (const ConfigError& e) {
      raise(classes().config, e.what());
    } catch (const ShapeError& e) {
      raise(classes().shape, e.what());
    } catch (const EstimationError& e) {
      raise(classes().estimation, e.what());
    } catch (const Error& e) {
      raise(classes().base, e.what());
    }
  });
}

}  // namespace f1ope::python
