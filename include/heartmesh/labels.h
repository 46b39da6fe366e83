// The label table used by every heartmesh label map, surface label and mesh region.
//
// heartmesh numbering (default):            TotalSegmentator "heartchambers_highres" numbering
//   0 background                              (and MM-WHS as distributed in shared/data):
//   1 LV  left-ventricle blood pool             1 myocardium, 2 LA, 3 LV, 4 RA, 5 RV,
//   2 RV  right-ventricle blood pool            6 aorta, 7 pulmonary artery
//   3 LA  left-atrium blood pool
//   4 RA  right-atrium blood pool
//   5 AO  aorta lumen
//   6 PA  pulmonary-artery lumen
//   7 myocardium / muscle wall
// Phantom truth maps use further labels for clutter: 8 bone, 9 thin vessel, 10 left-right bridge,
// 11 lung.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace heartmesh {

enum Label : int16_t {
  kBackground = 0,
  kLV = 1,
  kRV = 2,
  kLA = 3,
  kRA = 4,
  kAO = 5,
  kPA = 6,
  kMyocardium = 7,
  kBone = 8,
  kVessel = 9,
  kBridge = 10,
  kLung = 11,
};

constexpr int kCompartmentCount = 6;  ///< LV .. PA are labels 1 .. 6
constexpr std::array<Label, 6> kCompartments{kLV, kRV, kLA, kRA, kAO, kPA};

constexpr bool is_compartment(int l) { return l >= kLV && l <= kPA; }
/// Left heart: LV, LA, AO. Right heart: RV, RA, PA.
constexpr bool is_left(int l) { return l == kLV || l == kLA || l == kAO; }

constexpr std::string_view label_name(int l) {
  constexpr std::array<std::string_view, 12> names{"background", "LV",         "RV",   "LA",     "RA",     "AO",
                                                   "PA",         "myocardium", "bone", "vessel", "bridge", "lung"};
  return l >= 0 && l < 12 ? names[static_cast<size_t>(l)] : std::string_view("unknown");
}

/// The compartment named LV, RV, LA, RA, AO or PA; 0 for any other name.
constexpr int16_t compartment_from_name(std::string_view name) {
  for (int l = kLV; l <= kPA; ++l)
    if (label_name(l) == name) return static_cast<int16_t>(l);
  return 0;
}
/// heartmesh label -> TotalSegmentator heart-chamber label (0 where it has none).
constexpr int16_t to_totalsegmentator(int l) {
  constexpr std::array<int16_t, 8> t{0, 3, 5, 2, 4, 6, 7, 1};
  return l >= 0 && l < 8 ? t[static_cast<size_t>(l)] : 0;
}
/// TotalSegmentator / MM-WHS label -> heartmesh label.
constexpr int16_t from_totalsegmentator(int l) {
  constexpr std::array<int16_t, 8> t{0, kMyocardium, kLA, kLV, kRA, kRV, kAO, kPA};
  return l >= 0 && l < 8 ? t[static_cast<size_t>(l)] : 0;
}

}  // namespace heartmesh
