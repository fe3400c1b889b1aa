// HDF5 storage of a Dataset (one file per split: train.h5, eval.h5), readable from Python with
// h5py. Layout (schema_version 1) is documented in docs/dataset.md; names follow D4RL/Minari
// (observations/*, actions, rewards/*, terminals, timeouts). libhdf5 stays behind this seam:
// hdf5.h is never included by public headers.
//
// Writing is atomic (core/atomic_file.hpp): the file appears under its final name only when it
// is complete. Files are deterministic: object modification times are not recorded, so the same
// Dataset always produces the same bytes. Every per-transition dataset is chunked, shuffled,
// deflate-compressed and Fletcher-32 checksummed, so corruption is detected on read.
//
// Reading checks the schema version, every dataset's presence, rank, shape and dtype, and the
// dataset invariants (Dataset::validate). All failures throw IoError naming the file and the
// dataset/attribute path; HDF5's own error printing is silenced.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "f1ope/data/dataset.hpp"

namespace f1ope::data {

struct WriteOptions {
  int compression_level = 4;  ///< deflate level 0..9 (0 = no compression)
  /// Called after each HDF5 dataset is written with its path (e.g. "/observations/lidar"), for
  /// progress reporting. An exception thrown here aborts the write; no file is left behind.
  std::function<void(const std::string& hdf5_path)> on_dataset_written;
};

/// Writes ds to `path` atomically. Throws ShapeError (data.E100) if ds violates its invariants,
/// ConfigError for bad options, IoError (data.E101..) for HDF5/file-system failures.
void write_dataset(const std::filesystem::path& path, const Dataset& ds, const WriteOptions& options = {});

/// Reads a whole dataset. Throws IoError: missing/unreadable file (data.E110), not an HDF5 file
/// or truncated/corrupt (data.E111), foreign HDF5 file without our schema (data.E112),
/// unsupported schema version (data.E113), missing dataset or attribute (data.E114), wrong
/// rank/shape (data.E115), wrong dtype (data.E116), failed read e.g. checksum error (data.E117),
/// inconsistent contents (data.E118).
Dataset read_dataset(const std::filesystem::path& path);

/// Reads only the root attributes (cheap). Same errors as read_dataset for the attributes.
DatasetMetadata read_metadata(const std::filesystem::path& path);

}  // namespace f1ope::data
