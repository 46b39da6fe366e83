// The stuffing's parameters: their check and the paper's presets (stuff.h), apart from the
// stuffing itself so that the recipe's readers link without it.
#include "heartmesh/error.h"
#include "heartmesh/stuff.h"

namespace heartmesh {

void check_params(const StuffParams& P) {
  if (!(P.spacing_mm > 0)) throw InvalidParameter("lattice spacing must be > 0 mm");
  if (!(P.alpha_long > 0 && P.alpha_long < 0.5 && P.alpha_short > 0 && P.alpha_short < 0.5))
    throw InvalidParameter("alpha_long and alpha_short must lie in (0, 0.5)");
}

StuffParams stuff_preset(const std::string& name) {
  StuffParams p;
  if (name == "angles-10.7") return p;
  if (name == "angles-8.9") {
    p.alpha_long = 0.21509;
    p.alpha_short = 0.35900;
    return p;
  }
  throw InvalidParameter("unknown stuffing preset '" + name + "' (use angles-10.7 or angles-8.9)");
}

}  // namespace heartmesh
