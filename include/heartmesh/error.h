// The exception family. Every stage checks its input where it enters and throws one of these with
// a message a person can act on; the CLI prints the message on one line and exits non-zero with
// the exit code of the kind.
#pragma once

#include <stdexcept>
#include <string>

namespace heartmesh {

/// Base of all heartmesh errors.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  /// Process exit code for this kind of failure (the CLI returns it).
  virtual int exit_code() const { return 1; }
};

/// A file that cannot be read: missing, unknown format, corrupt or truncated.
class IoError : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 3; }
};

/// Input that was read but cannot be used: a 2-D image, no contrast, empty surface, bad recipe.
class InvalidInput : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 4; }
};

/// A parameter outside its valid range (isovalue outside the data, weight <= 0, ...).
class InvalidParameter : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 5; }
};

/// A stage ran but produced nothing usable (an empty isosurface, no heart found).
class EmptyResult : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 6; }
};

/// A request that would need more memory than the machine can give (estimated before allocating).
class ResourceError : public Error {
 public:
  using Error::Error;
  int exit_code() const override { return 7; }
};

}  // namespace heartmesh
