// Python-side handles of library objects shared by several binding files.
#pragma once

#include <memory>
#include <string>

#include <nanobind/nanobind.h>

#include "f1ope/data/dataset.hpp"

namespace f1ope::python {

/// A dataset shared by its Python object and every numpy view of its columns.
struct DatasetHandle {
  std::shared_ptr<const data::Dataset> ds;
  std::string path;
};

/// The observation columns of a dataset as a dict of views (data.cpp).
nanobind::dict observation_views(const DatasetHandle& h);

}  // namespace f1ope::python

namespace f1ope::map {
struct TrackMap;
}
namespace f1ope::python {
/// A loaded map shared by its Python object and the agents built on it.
struct MapHandle {
  std::shared_ptr<const map::TrackMap> map;
};
}  // namespace f1ope::python
