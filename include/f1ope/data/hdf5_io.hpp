// HDF5 storage of a Dataset (one file per split: train.h5, eval.h5), readable and writable from
// Python with h5py. Layout (schema_version 2; version 1 is still read) is documented in
// docs/dataset.md with its required and optional fields; names follow D4RL/Minari
// (observations/*, actions, rewards/*, terminals, timeouts). libhdf5 stays behind this seam:
// hdf5.h is never included by public headers.
//
// Writing is atomic (core/atomic_file.hpp): the file appears under its final name only when it
// is complete. Files are deterministic: object modification times are not recorded, so the same
// Dataset always produces the same bytes. Files are self-checking: the 1.10 file format
// checksums every metadata block (superblock, object headers with their attributes, chunk
// indexes), every dataset — strings included, stored fixed-length — is chunked and Fletcher-32
// checksummed, so a damaged byte is an error on read (data.E111/E117), never a crash or silently
// changed data.
//
// Reading is tolerant in types and strict in contents: float columns may be float32 or float64,
// flags bool (h5py's enum) or any integer holding 0/1, ids any integer width; fields the
// estimators do not need (true_pose, timestamps, world, final observations, ...) may be absent
// and are reported once as a warning (data.E1710); what the estimators need must be present,
// consistent and finite (NaN/Inf: data.E1701). All failures throw IoError naming the file and the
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

struct ReadOptions {
  /// Receives each warning text ("[f1ope.data.E17xx] dataset file ...: ..."). Empty: the default
  /// print_warning_once (stderr, each distinct warning once per process).
  std::function<void(const std::string& message)> on_warning;
};

/// Prints "warning: <message>" to stderr unless this process already printed the same message.
void print_warning_once(const std::string& message);

/// Reads a whole dataset. Throws IoError: missing/unreadable file (data.E110), not an HDF5 file
/// or truncated/corrupt (data.E111), foreign HDF5 file without our schema (data.E112),
/// unsupported schema version (data.E113), missing dataset or attribute (data.E114), wrong
/// rank/shape (data.E115), wrong dtype (data.E116), failed read e.g. checksum error (data.E117),
/// inconsistent contents (data.E118).
/// Also data.E1701: a non-finite value in a column the estimators read (observations, actions,
/// log-probs, rewards, final observations). Warnings (to options.on_warning, reading goes on):
/// data.E1710 optional fields absent (listed in one message), data.E1711 no map hash (map check
/// off), data.E1712 no collection id (set check off), data.E1713 no behaviour log-probs.
Dataset read_dataset(const std::filesystem::path& path);
Dataset read_dataset(const std::filesystem::path& path, const ReadOptions& options);

/// Reads only the root attributes (cheap). Same errors as read_dataset for the attributes.
DatasetMetadata read_metadata(const std::filesystem::path& path);

}  // namespace f1ope::data
