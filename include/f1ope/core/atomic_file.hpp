// Atomic output: write to "<path>.tmp.<pid>" in the same directory, flush, then rename over the
// final name. An interrupted run never leaves a half-written file under the final name.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace f1ope {

/// Path of the temporary sibling used while writing `final_path`.
std::filesystem::path temp_path_for(const std::filesystem::path& final_path);

/// Calls write(tmp_path) and then renames tmp_path -> final_path. If write throws, the temporary
/// is removed and the exception propagates; final_path is untouched. Creates parent directories.
void write_atomically(const std::filesystem::path& final_path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// Atomically writes a text/binary string to a file.
void write_file_atomically(const std::filesystem::path& final_path, const std::string& contents);

/// Reads a whole file; throws IoError naming the file when it cannot be opened.
std::string read_file(const std::filesystem::path& path);

}  // namespace f1ope
