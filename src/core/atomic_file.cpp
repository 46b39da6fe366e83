#include "core/atomic_file.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>

#include "heartmesh/error.h"

namespace heartmesh {

void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path&)>& write) {
  namespace fs = std::filesystem;
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  // Keep the real extension last: ITK and friends choose the writer from it.
  const std::string ext = full_extension(path);
  std::string stem = path.filename().string();
  stem = stem.substr(0, stem.size() - ext.size());
  const fs::path tmp = path.parent_path() / (stem + ".part-" + std::to_string(::getpid()) + ext);
  errno = 0;
  try {
    write(tmp);
    fs::rename(tmp, path);
  } catch (const IoError& e) {
    // The message names the file the user asked for, and why the system refused, where it says.
    const int why = errno;
    std::error_code ec;
    fs::remove(tmp, ec);
    std::string msg = e.what();
    for (size_t at; (at = msg.find(tmp.string())) != std::string::npos;)
      msg.replace(at, tmp.string().size(), path.string());
    if (why == ENOSPC || why == EFBIG || why == EDQUOT) msg += " (" + std::string(std::strerror(why)) + ")";
    throw IoError(msg);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

std::string full_extension(const std::filesystem::path& p) {
  std::string name = p.filename().string();
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
  for (const char* compound : {".nii.gz", ".tar.gz"}) {
    std::string c = compound;
    if (name.size() > c.size() && name.compare(name.size() - c.size(), c.size(), c) == 0) return c;
  }
  const auto dot = name.rfind('.');
  return dot == std::string::npos ? std::string() : name.substr(dot);
}

}  // namespace heartmesh
