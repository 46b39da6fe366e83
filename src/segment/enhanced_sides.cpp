// EnhancedSides as the recipe writes it (enhancement.h), apart from the search for a side not
// enhanced so that the recipe's readers link without it.
#include "heartmesh/enhancement.h"
#include "heartmesh/error.h"

namespace heartmesh {

std::string to_string(EnhancedSides s) {
  switch (s) {
    case EnhancedSides::kLeft:
      return "left";
    case EnhancedSides::kRight:
      return "right";
    default:
      return "both";
  }
}

EnhancedSides enhanced_sides_from_string(const std::string& s) {
  if (s == "both") return EnhancedSides::kBoth;
  if (s == "left") return EnhancedSides::kLeft;
  if (s == "right") return EnhancedSides::kRight;
  throw InvalidInput("recipe key 'segment.enhanced' must be \"both\", \"left\", \"right\" or null, not \"" + s + "\"");
}

}  // namespace heartmesh
