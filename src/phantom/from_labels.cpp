#include <sstream>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "phantom/noise.h"

namespace heartmesh {

FromLabelsParams mmwhs_ct_params() {
  FromLabelsParams p;
  p.hu = {{0, 40}, {1, 110}};
  for (int l = 2; l <= 7; ++l) p.hu[l] = 380;
  p.hu_default = 40;
  return p;
}

void parse_hu_table(const std::string& text, FromLabelsParams& p) {
  std::istringstream is(text);
  std::string item;
  p.hu.clear();
  while (std::getline(is, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw InvalidParameter("bad HU table entry '" + item + "' (expected label=HU)");
    const std::string key = item.substr(0, eq), val = item.substr(eq + 1);
    try {
      const double hu = std::stod(val);
      if (key == "default")
        p.hu_default = hu;
      else
        p.hu[std::stoi(key)] = hu;
    } catch (const std::logic_error&) {
      throw InvalidParameter("bad HU table entry '" + item + "' (expected label=HU)");
    }
  }
}

Volume ct_from_labels(const LabelMap& labels, const FromLabelsParams& p) {
  Volume ct(labels.grid);
  std::array<float, 65536> lut{};
  for (int l = -32768; l < 32768; ++l) {
    const auto it = p.hu.find(l);
    lut[static_cast<size_t>(l + 32768)] = static_cast<float>(it == p.hu.end() ? p.hu_default : it->second);
  }
  for (size_t i = 0; i < ct.data.size(); ++i) ct.data[i] = lut[static_cast<size_t>(labels.data[i] + 32768)];
  phantom::blur_and_noise(ct, p.blur_mm, p.noise_hu, p.seed);
  return ct;
}

}  // namespace heartmesh
