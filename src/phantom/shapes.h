// Analytic solids for the phantom: each answers "is x inside, after inflating by t mm?".
// Spheres, cylinders, tubes and torus arcs inflate exactly by t; ellipsoids inflate their
// semi-axes by t (exact thickness t along the principal axes).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "heartmesh/geometry.h"

namespace heartmesh::phantom {

struct Box {
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  bool contains(const Vec3& p, double pad) const {
    return p.x >= lo.x - pad && p.x <= hi.x + pad && p.y >= lo.y - pad && p.y <= hi.y + pad && p.z >= lo.z - pad &&
           p.z <= hi.z + pad;
  }
  void add(const Vec3& p, double r) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a] - r);
      hi[a] = std::max(hi[a], p[a] + r);
    }
  }
};

struct Shape {
  enum class Kind { Ellipsoid, Cylinder, Tube, TorusArc };
  Kind kind = Kind::Ellipsoid;
  Vec3 a, b;              // ellipsoid: centre, semi-axes; cylinder/tube: end points; torus: centre, e1
  double r0 = 0, r1 = 0;  // radii (tube tapers r0 -> r1); torus: major r0, minor r1
  Vec3 e2{0, 0, 1};       // torus: second in-plane axis (the arc spans angles 0..pi from e1 to e2)
  Box box;                // not inflated

  bool inside(const Vec3& p, double t = 0) const {
    if (!box.contains(p, t)) return false;
    switch (kind) {
      case Kind::Ellipsoid: {
        const Vec3 d = p - a;
        const double x = d.x / (b.x + t), y = d.y / (b.y + t), z = d.z / (b.z + t);
        return x * x + y * y + z * z <= 1.0;
      }
      case Kind::Cylinder: {
        const Vec3 u = b - a;
        const double L = norm(u);
        const double s = dot(p - a, u) / L;
        if (s < -t || s > L + t) return false;
        return norm2(p - a - u * (s / L)) <= (r0 + t) * (r0 + t);
      }
      case Kind::Tube: {
        const Vec3 u = b - a;
        const double s = std::clamp(dot(p - a, u) / norm2(u), 0.0, 1.0);
        const double r = r0 + (r1 - r0) * s + t;
        return norm2(p - (a + u * s)) <= r * r;
      }
      case Kind::TorusArc: {
        const Vec3 d = p - a;
        const double q1 = dot(d, b), q2 = dot(d, e2);
        if (q2 < 0) return false;
        const Vec3 e3 = cross(b, e2);
        const double n = dot(d, e3);
        const double rho = std::sqrt(q1 * q1 + q2 * q2) - r0;
        return rho * rho + n * n <= (r1 + t) * (r1 + t);
      }
    }
    return false;
  }
};

inline Shape ellipsoid(Vec3 c, Vec3 semi) {
  Shape s;
  s.kind = Shape::Kind::Ellipsoid;
  s.a = c;
  s.b = semi;
  s.box.lo = c - semi;
  s.box.hi = c + semi;
  return s;
}
inline Shape cylinder(Vec3 a, Vec3 b, double r) {
  Shape s;
  s.kind = Shape::Kind::Cylinder;
  s.a = a;
  s.b = b;
  s.r0 = r;
  s.box.add(a, r);
  s.box.add(b, r);
  return s;
}
inline Shape tube(Vec3 a, Vec3 b, double r0, double r1) {
  Shape s = cylinder(a, b, std::max(r0, r1));
  s.kind = Shape::Kind::Tube;
  s.r0 = r0;
  s.r1 = r1;
  return s;
}
/// Upper half torus: centre c, in-plane unit axis e1 (horizontal), e2 = +z; major R, minor r.
inline Shape torus_arc(Vec3 c, Vec3 e1, double R, double r) {
  Shape s;
  s.kind = Shape::Kind::TorusArc;
  s.a = c;
  s.b = normalized(e1);
  s.r0 = R;
  s.r1 = r;
  s.box.add(c, R + r);
  return s;
}

}  // namespace heartmesh::phantom
