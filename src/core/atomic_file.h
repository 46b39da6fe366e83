// Writing a file so that a failure never leaves a half-written file under the final name:
// write to "<name>.part-<pid>" in the same directory, then rename.
#pragma once

#include <filesystem>
#include <functional>

namespace heartmesh {

/// Calls write(tmp_path), then renames tmp_path to `path`. On any exception the temporary file is
/// removed and the exception propagates. Creates the parent directory if needed.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path&)>& write);

/// Lower-case extension including compound ones (".nii.gz").
std::string full_extension(const std::filesystem::path& p);

}  // namespace heartmesh
