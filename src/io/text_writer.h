// A buffered text writer for large ASCII mesh files: numbers by std::to_chars (shortest exact
// round-trip for doubles), flushed to the stream in 1 MB blocks. Several times faster than
// iostream formatting.
#pragma once

#include <charconv>
#include <ostream>
#include <string>

namespace heartmesh {

class TextWriter {
 public:
  explicit TextWriter(std::ostream& os) : os_(os) { buf_.reserve(kBlock + 64); }
  ~TextWriter() { flush(); }
  TextWriter& operator<<(double x) { return num(x); }
  TextWriter& operator<<(float x) { return num(x); }
  TextWriter& operator<<(int x) { return num(x); }
  TextWriter& operator<<(long x) { return num(x); }
  TextWriter& operator<<(long long x) { return num(x); }
  TextWriter& operator<<(unsigned long x) { return num(x); }
  TextWriter& operator<<(unsigned x) { return num(x); }
  TextWriter& operator<<(short x) { return num(static_cast<int>(x)); }
  TextWriter& operator<<(char c) {
    buf_ += c;
    return maybe_flush();
  }
  TextWriter& operator<<(const char* s) {
    buf_ += s;
    return maybe_flush();
  }
  TextWriter& operator<<(const std::string& s) {
    buf_ += s;
    return maybe_flush();
  }
  void flush() {
    os_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    buf_.clear();
  }

 private:
  static constexpr size_t kBlock = 1 << 20;
  template <class T>
  TextWriter& num(T x) {
    char tmp[64];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, x);
    buf_.append(tmp, r.ptr);
    return maybe_flush();
  }
  TextWriter& maybe_flush() {
    if (buf_.size() >= kBlock) flush();
    return *this;
  }
  std::ostream& os_;
  std::string buf_;
};

}  // namespace heartmesh
