// Writes a C++ source defining `extern const char NAME[]` (the bytes of FILE, then a NUL) and
// `extern const size_t NAMESize` (without the NUL): how the build puts the report's 3-D view
// page (web/, bundled by esbuild) into the library. Usage: embed NAME FILE OUT.cpp
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: embed NAME FILE OUT.cpp\n";
    return 2;
  }
  std::ifstream in(argv[2], std::ios::binary);
  if (!in) {
    std::cerr << "embed: cannot read " << argv[2] << "\n";
    return 1;
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream out(argv[3], std::ios::binary);
  const std::string name = argv[1];
  out << "#include <cstddef>\nextern const char " << name << "[];\nextern const std::size_t " << name
      << "Size;\nconst char " << name << "[] = {";
  for (size_t i = 0; i < bytes.size(); ++i) {
    if (i % 32 == 0) out << "\n";
    out << static_cast<int>(static_cast<unsigned char>(bytes[i])) << ",";
  }
  out << "0};\nconst std::size_t " << name << "Size = " << bytes.size() << ";\n";
  if (!out) {
    std::cerr << "embed: cannot write " << argv[3] << "\n";
    return 1;
  }
  return 0;
}
