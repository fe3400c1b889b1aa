// Shared pieces of the nanobind bindings (python/src/*.cpp, one file per library module):
// error translation, zero-copy numpy views of Eigen storage, array -> Eigen conversion.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <string>
#include <utility>

#include "f1ope/core/error.hpp"

namespace f1ope::python {

namespace nb = nanobind;

// One binding function per library module, called by module.cpp in layer order.
void bind_errors(nb::module_& m);
void bind_map(nb::module_& m);
void bind_sim(nb::module_& m);
void bind_agents(nb::module_& m);
void bind_data(nb::module_& m);
void bind_nn(nb::module_& m);
void bind_ope(nb::module_& m);
void bind_eval(nb::module_& m);

/// A read-only numpy array over `n` x `cols` elements at `data` (row stride `row_stride`
/// elements, column stride 1 unless given), kept alive by `owner`: no copy.
template <typename T>
nb::ndarray<nb::numpy, const T> view(const T* data, std::size_t rows, std::size_t cols, nb::handle owner,
                                     std::int64_t row_stride, std::int64_t col_stride = 1) {
  const std::size_t shape[2] = {rows, cols};
  const std::int64_t strides[2] = {row_stride, col_stride};
  return nb::ndarray<nb::numpy, const T>(data, 2, shape, owner, strides);
}
template <typename T>
nb::ndarray<nb::numpy, const T> view(const T* data, std::size_t n, nb::handle owner) {
  const std::size_t shape[1] = {n};
  const std::int64_t strides[1] = {1};
  return nb::ndarray<nb::numpy, const T>(data, 1, shape, owner, strides);
}

/// A numpy array that owns a moved-in Eigen object (no copy of its storage).
template <typename EigenObject>
nb::ndarray<nb::numpy, typename EigenObject::Scalar> to_numpy(EigenObject&& value) {
  using Scalar = typename EigenObject::Scalar;
  auto* heap = new EigenObject(std::move(value));
  nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<EigenObject*>(p); });
  const std::size_t rows = static_cast<std::size_t>(heap->rows());
  const std::size_t cols = static_cast<std::size_t>(heap->cols());
  if constexpr (EigenObject::ColsAtCompileTime == 1) {
    const std::size_t shape[1] = {rows};
    return nb::ndarray<nb::numpy, Scalar>(heap->data(), 1, shape, owner);
  } else {
    const std::size_t shape[2] = {rows, cols};
    const std::int64_t strides[2] = {
        EigenObject::IsRowMajor ? static_cast<std::int64_t>(cols) : 1,
        EigenObject::IsRowMajor ? 1 : static_cast<std::int64_t>(rows)};
    return nb::ndarray<nb::numpy, Scalar>(heap->data(), 2, shape, owner, strides);
  }
}

/// Any-strided 2-D / 1-D CPU arrays as the bindings accept them (numpy converts dtypes first).
template <typename T>
using Array2 = nb::ndarray<const T, nb::ndim<2>, nb::device::cpu>;
template <typename T>
using Array1 = nb::ndarray<const T, nb::ndim<1>, nb::device::cpu>;

/// Copies a 2-D array into an Eigen matrix of the requested layout (strides honoured).
template <typename Matrix, typename T>
Matrix to_eigen(const Array2<T>& a) {
  Matrix out(static_cast<Eigen::Index>(a.shape(0)), static_cast<Eigen::Index>(a.shape(1)));
  const auto v = a.view();
  for (std::size_t i = 0; i < a.shape(0); ++i)
    for (std::size_t j = 0; j < a.shape(1); ++j)
      out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = static_cast<typename Matrix::Scalar>(v(i, j));
  return out;
}
template <typename Vector, typename T>
Vector to_eigen(const Array1<T>& a) {
  Vector out(static_cast<Eigen::Index>(a.shape(0)));
  const auto v = a.view();
  for (std::size_t i = 0; i < a.shape(0); ++i)
    out(static_cast<Eigen::Index>(i)) = static_cast<typename Vector::Scalar>(v(i));
  return out;
}

}  // namespace f1ope::python
