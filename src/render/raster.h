// A small software renderer for the report: RGB images, orthographic z-buffered triangles with
// Lambert shading, and the label colour table.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "heartmesh/geometry.h"

namespace heartmesh::render {

struct Image {
  int w = 0, h = 0;
  std::vector<uint8_t> rgb;  // row-major, top row first
  Image(int width, int height, uint8_t bg = 255)
      : w(width), h(height), rgb(static_cast<size_t>(3 * width * height), bg) {}
  void set(int x, int y, std::array<uint8_t, 3> c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    const size_t i = static_cast<size_t>(3 * (y * w + x));
    rgb[i] = c[0];
    rgb[i + 1] = c[1];
    rgb[i + 2] = c[2];
  }
};

/// Colour of a heartmesh label (labels.h); 0 and unknown are light grey.
std::array<uint8_t, 3> label_color(int label);

/// An orthographic camera: image u along `right`, v along -`up`, depth along `forward`
/// (towards the scene); the box [lo, hi] is fitted into the image.
struct Camera {
  Vec3 right{1, 0, 0}, up{0, 0, 1}, forward{0, 1, 0};
  Vec3 lo, hi;
};

/// Renders triangles (vertex positions, index triples, a colour per triangle) into `img`.
void draw_triangles(Image& img, const Camera& cam, const std::vector<Vec3>& v,
                    const std::vector<std::array<int32_t, 3>>& t, const std::vector<std::array<uint8_t, 3>>& color);

}  // namespace heartmesh::render
