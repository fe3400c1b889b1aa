// Where f1ope finds its data files (profiles/, worlds/, agents/, the bundled maps/) when a relative
// path does not exist under the working directory: one function that every loader (world, map,
// agent spec, benchmark profile) calls, so an installed f1ope_cli runs from any directory.
#pragma once

#include <filesystem>
#include <vector>

namespace f1ope {

/// The data directories searched, in order: $F1OPE_DATA_DIR (when set), then
/// <directory of the running executable>/../share/f1ope (an installed tree, bin/ beside share/),
/// then <directory of the running executable>/share/f1ope (the build tree, which links the source
/// tree's data there). Only directories that exist are listed.
std::vector<std::filesystem::path> data_dirs();

/// `path` itself when it exists or is absolute; else the first data_dirs() entry `dir / path`
/// that exists; else `path` unchanged (the caller's "cannot read" error then names it).
std::filesystem::path resolve_data_path(const std::filesystem::path& path);

}  // namespace f1ope
