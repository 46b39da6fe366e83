// Reading one section of a JSON document (the recipe) strictly: unknown keys and values of the
// wrong type are errors naming the key's full path. Every parameter struct reads its own section
// through this class, so the rules are stated once.
#pragma once

#include <cmath>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "heartmesh/error.h"

namespace heartmesh {

class JsonSection {
 public:
  /// `where` is the section's path ("offset", "offset.thickness_mm"; "" for the document).
  /// Throws InvalidInput unless j is an object whose keys are all in `known`.
  JsonSection(const nlohmann::json& j, std::string where, const std::set<std::string>& known)
      : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) throw InvalidInput("recipe section '" + where_ + "' must be a JSON object");
    for (const auto& [k, v] : j_.items())
      if (!known.count(k)) throw InvalidInput("unknown recipe key '" + path(k) + "'");
  }

  bool has(const std::string& k) const { return j_.contains(k) && !j_[k].is_null(); }
  const nlohmann::json& operator[](const std::string& k) const { return j_[k]; }
  std::string path(const std::string& k) const { return where_.empty() ? k : where_ + "." + k; }

  /// The number at k; unset when absent or null.
  std::optional<double> number(const std::string& k) const {
    if (!has(k)) return std::nullopt;
    if (!j_[k].is_number()) throw InvalidInput("recipe key '" + path(k) + "' must be a number or null");
    return j_[k].get<double>();
  }
  /// Sets x to the number at k when there is one.
  void read(const std::string& k, double& x) const {
    if (auto v = number(k)) x = *v;
  }
  bool boolean(const std::string& k, bool dflt) const {
    if (!j_.contains(k)) return dflt;
    if (!j_[k].is_boolean()) throw InvalidInput("recipe key '" + path(k) + "' must be true or false");
    return j_[k].get<bool>();
  }
  /// The integer at k within [lo, hi], or dflt when absent; `what` completes the error message.
  int integer(const std::string& k, int dflt, int lo, int hi, const std::string& what) const {
    const auto v = number(k);
    if (!v) return dflt;
    if (*v != std::floor(*v) || *v < lo || *v > hi) throw InvalidInput("recipe key '" + path(k) + "' must be " + what);
    return static_cast<int>(*v);
  }

 private:
  const nlohmann::json& j_;
  std::string where_;
};

/// An optional number as JSON (null when unset).
inline nlohmann::json json_or_null(const std::optional<double>& x) {
  return x ? nlohmann::json(*x) : nlohmann::json(nullptr);
}

}  // namespace heartmesh
