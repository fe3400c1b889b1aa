// Atomic output: write to "<target>.tmp.<pid>" in the target's directory, flush, then rename over
// the final name. An interrupted run never leaves a half-written file under the final name.
//
// Safety of outputs (every writer goes through write_atomically):
//  - an existing output that is not a regular file (directory, FIFO, character/block device,
//    socket) is refused (io.E1401): the rename would replace it by a regular file;
//  - an output that is a symbolic link writes through to its target: the temporary file lives in
//    the target's directory and is renamed over the target, the link stays (a dangling link
//    creates its target);
//  - temporaries "<name>.tmp.<pid>" left in the target's directory by dead processes of this host
//    are removed on the next write to that directory.
// check_outputs() is the guard a front end calls once, before any work, with its output paths and
// the set of its input paths: it also refuses an output that is the same file (device + inode)
// as an input, an output under an existing file, and two outputs naming one file.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace f1ope {

/// Path of the temporary sibling used while writing `final_path` (in the directory of the file
/// the write lands on: a symlink's target).
std::filesystem::path temp_path_for(const std::filesystem::path& final_path);

/// The file a write to `path` replaces: `path` itself, or the (recursively resolved) target when
/// `path` is a symbolic link. Throws IoError io.E1404 on a symlink loop.
std::filesystem::path write_target(const std::filesystem::path& path);

/// Calls write(tmp_path) and then renames tmp_path -> write_target(final_path). If write throws,
/// the temporary is removed and the exception propagates; the target is untouched. Creates
/// parent directories. Throws IoError io.E1401 when the target exists and is not a regular file.
void write_atomically(const std::filesystem::path& final_path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// Atomically writes a text/binary string to a file.
void write_file_atomically(const std::filesystem::path& final_path, const std::string& contents);

/// Reads a whole file; throws IoError naming the file when it cannot be opened or is not a
/// regular file (io.E005; a directory or device: io.E1405).
std::string read_file(const std::filesystem::path& path);

/// Removes "<name>.tmp.<pid>" files in `dir` whose process no longer exists (this host's pids);
/// returns how many were removed. Called by write_atomically for the target's directory.
int remove_stale_temporaries(const std::filesystem::path& dir);

/// A path as recorded inside an output file: relative to the current directory when it lies
/// under it, else unchanged; so files written from one checkout are byte-identical on any machine.
std::filesystem::path portable_path(const std::filesystem::path& p);

/// One output of a command: the path, whether it is a file or a directory of files, and the
/// flag that named it (for messages, e.g. "--out").
struct OutputPath {
  enum class Kind { kFile, kDirectory };
  std::filesystem::path path;
  Kind kind = Kind::kFile;
  std::string what = "output";
};

/// The output path guard (see the file comment). Empty paths are ignored (optional outputs);
/// inputs that do not exist are ignored. Throws IoError:
///   io.E1401  an existing file output is a directory, FIFO, device or socket
///   io.E1402  a file output is the same file (device + inode, through symlinks) as an input
///   io.E1403  an output's parent path is an existing non-directory (e.g. --out under a file)
///   io.E1406  a directory output exists and is not a directory
///   io.E1407  two outputs are the same file
/// Creates nothing.
void check_outputs(const std::vector<OutputPath>& outputs, const std::vector<std::filesystem::path>& inputs);

}  // namespace f1ope
