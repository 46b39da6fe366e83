// The fuzz harnesses' shared part: each input is written to a file (our parsers read paths) and
// given to one reader; a heartmesh::Error is the reader refusing the input, as it must; anything
// else (a crash, a sanitizer report, another exception) is a finding.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "heartmesh/error.h"

namespace heartmesh::fuzz {

/// Writes the input to a file of this process with extension `ext` and calls `read` on it.
inline int read_as_file(const uint8_t* data, size_t size, const std::string& ext,
                        const std::function<void(const std::filesystem::path&)>& read) {
  static const std::filesystem::path dir = [] {
    const char* shm = "/dev/shm";
    std::filesystem::path d = std::filesystem::exists(shm) ? shm : std::filesystem::temp_directory_path();
    return d / ("heartmesh-fuzz-" + std::to_string(::getpid()));
  }();
  std::filesystem::create_directories(dir);
  const std::filesystem::path p = dir / ("input" + ext);
  {
    std::ofstream os(p, std::ios::binary | std::ios::trunc);
    os.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    read(p);
  } catch (const heartmesh::Error&) {
  }
  return 0;
}

}  // namespace heartmesh::fuzz
