// SPDX-License-Identifier: MIT
/// @file
/// A tiny software renderer for looking at objects and sensed clouds without
/// a viewer: orthographic z-buffered flat shading of meshes, point splats
/// coloured by sensor, depth images in grey, and an uncompressed PNG writer
/// (stored deflate blocks, no zlib needed). Used by `afford objects --png`
/// and `afford sense --png`.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "depth_camera.hpp"

namespace afford::scene::preview {

/// An 8-bit RGB image, row-major.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<Rgb> pixels;
  Image() = default;
  Image(int w, int h, Rgb background = {255, 255, 255})
      : width(w),
        height(h),
        pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), background) {}
  Rgb& at(int x, int y) {
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x)];
  }
};

namespace detail {
inline std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0) {
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1U) ^ (0xEDB88320U & (0U - (crc & 1U)));
  }
  return ~crc;
}
inline void put_be32(std::vector<std::uint8_t>& v, std::uint32_t x) {
  for (int s = 24; s >= 0; s -= 8)
    v.push_back(static_cast<std::uint8_t>(x >> static_cast<unsigned>(s)));
}
inline void chunk(std::ostream& out, const char* type, const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> buf;
  put_be32(buf, static_cast<std::uint32_t>(data.size()));
  buf.insert(buf.end(), type, type + 4);
  buf.insert(buf.end(), data.begin(), data.end());
  put_be32(buf, crc32(buf.data() + 4, buf.size() - 4));
  out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
}
}  // namespace detail

/// Writes @p img as a PNG (8-bit RGB, zlib stream of stored blocks), atomically.
inline void write_png(const std::filesystem::path& path, const Image& img) {
  std::vector<std::uint8_t> raw;
  raw.reserve(static_cast<std::size_t>(img.height) * (3 * static_cast<std::size_t>(img.width) + 1));
  for (int y = 0; y < img.height; ++y) {
    raw.push_back(0);  // filter: none
    for (int x = 0; x < img.width; ++x) {
      const Rgb& c = img.pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) +
                                static_cast<std::size_t>(x)];
      raw.insert(raw.end(), {c.r, c.g, c.b});
    }
  }
  std::vector<std::uint8_t> z{0x78, 0x01};
  std::uint32_t a = 1, b = 0;
  for (const std::uint8_t byte : raw) {
    a = (a + byte) % 65521U;
    b = (b + a) % 65521U;
  }
  for (std::size_t pos = 0; pos < raw.size() || pos == 0;) {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - pos);
    z.push_back(pos + n >= raw.size() ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(n & 0xFFU));
    z.push_back(static_cast<std::uint8_t>(n >> 8U));
    z.push_back(static_cast<std::uint8_t>(~n & 0xFFU));
    z.push_back(static_cast<std::uint8_t>((~n >> 8U) & 0xFFU));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos),
             raw.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
    if (n == 0) break;
  }
  detail::put_be32(z, (b << 16U) | a);
  std::vector<std::uint8_t> ihdr;
  detail::put_be32(ihdr, static_cast<std::uint32_t>(img.width));
  detail::put_be32(ihdr, static_cast<std::uint32_t>(img.height));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});
  write_file_atomically(path, [&](std::ostream& out) {
    const unsigned char sig[8] = {137, 80, 78, 71, 13, 10, 26, 10};
    out.write(reinterpret_cast<const char*>(sig), 8);
    detail::chunk(out, "IHDR", ihdr);
    detail::chunk(out, "IDAT", z);
    detail::chunk(out, "IEND", {});
  });
}

/// An orthographic view from azimuth/elevation (rad), fitted to a set of points.
struct View {
  Eigen::Vector3d right, up, forward;
  double scale = 1.0;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  int size = 400;

  View(double azimuth, double elevation, int pixels) : size(pixels) {
    forward = -Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                               std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
    up = right.cross(forward);
  }
  /// Scales and centres the view so every point fits with a margin.
  void fit(const std::vector<Eigen::Vector3d>& points) {
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (const auto& p : points) {
      const Eigen::Vector2d q(p.dot(right), p.dot(up));
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    const double extent = std::max((hi - lo).maxCoeff(), 1e-9);
    scale = 0.85 * size / extent;
    offset = 0.5 * (lo + hi);
  }
  /// Pixel x, y and depth (larger = farther).
  [[nodiscard]] Eigen::Vector3d project(const Eigen::Vector3d& p) const {
    return {0.5 * size + scale * (p.dot(right) - offset.x()),
            0.5 * size - scale * (p.dot(up) - offset.y()), p.dot(forward)};
  }
};

/// Fills the projected triangle (a, b, c) (pixel x, y and depth, see
/// View::project) into a size × size image with a depth test: a pixel whose
/// centre lies inside takes @p colour when its interpolated depth is nearer
/// than @p zbuf's. Degenerate (zero-area) triangles draw nothing.
inline void fill_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c, int size, std::vector<double>& zbuf,
                          std::vector<Rgb>& pixels, Rgb colour) {
  const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
  if (std::abs(area) < 1e-12) return;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int x1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int y1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5, py = y + 0.5;
      const double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
      const double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
      const double w2 = 1.0 - w0 - w1;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      const double z = w0 * a.z() + w1 * b.z() + w2 * c.z();
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(size) +
                            static_cast<std::size_t>(x);
      if (z < zbuf[i]) {
        zbuf[i] = z;
        pixels[i] = colour;
      }
    }
  }
}

/// Renders @p mesh flat-shaded (headlight plus a key light) in @p colour.
inline Image render_mesh(const TriangleMesh& mesh, double azimuth = 0.6, double elevation = 0.45,
                         int size = 400, Rgb colour = {200, 170, 120}) {
  View view(azimuth, elevation, size);
  view.fit(mesh.vertices);
  Image img(size, size);
  std::vector<double> zbuf(img.pixels.size(), std::numeric_limits<double>::infinity());
  std::vector<Rgb> base(img.pixels.size());
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (const auto& v : mesh.vertices) {
    zmin = std::min(zmin, v.dot(view.forward));
    zmax = std::max(zmax, v.dot(view.forward));
  }
  const Eigen::Vector3d key = (-view.forward + 0.6 * view.up + 0.4 * view.right).normalized();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    const Eigen::Vector3d a = view.project(mesh.vertices[t[0]]);
    const Eigen::Vector3d b = view.project(mesh.vertices[t[1]]);
    const Eigen::Vector3d c = view.project(mesh.vertices[t[2]]);
    const Eigen::Vector3d n = mesh.face_normal(f);
    const bool front = n.dot(view.forward) < 0.0;
    const double shade =
        0.25 + 0.45 * std::abs(n.dot(view.forward)) + 0.3 * std::max(0.0, n.dot(key));
    const Rgb shaded{
        static_cast<std::uint8_t>(std::min(255.0, colour.r * shade * (front ? 1.0 : 0.6))),
        static_cast<std::uint8_t>(std::min(255.0, colour.g * shade * (front ? 1.0 : 0.6))),
        static_cast<std::uint8_t>(std::min(255.0, colour.b * shade * (front ? 1.0 : 0.6)))};
    fill_triangle(a, b, c, size, zbuf, base, shaded);
  }
  // Depth cue: farther surfaces darker, so a container's far inner wall stands out from
  // the outer wall that faces the same way.
  const double span = std::max(zmax - zmin, 1e-9);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    if (!std::isfinite(zbuf[i])) continue;
    const double k = 1.0 - 0.45 * (zbuf[i] - zmin) / span;
    img.pixels[i] = {static_cast<std::uint8_t>(base[i].r * k),
                     static_cast<std::uint8_t>(base[i].g * k),
                     static_cast<std::uint8_t>(base[i].b * k)};
  }
  return img;
}

/// Renders @p cloud as depth-tested square splats coloured by sensor id.
inline Image render_cloud(const PointCloud& cloud, double azimuth = 0.6, double elevation = 0.45,
                          int size = 400, int splat = 2) {
  View view(azimuth, elevation, size);
  view.fit(cloud.points);
  Image img(size, size);
  std::vector<double> zbuf(img.pixels.size(), std::numeric_limits<double>::infinity());
  for (std::size_t p = 0; p < cloud.size(); ++p) {
    const Eigen::Vector3d q = view.project(cloud.points[p]);
    const Rgb c = cloud.has_sensor_ids() ? sensor_colour(cloud.sensor_ids[p]) : Rgb{80, 80, 80};
    for (int dy = 0; dy < splat; ++dy) {
      for (int dx = 0; dx < splat; ++dx) {
        const int x = static_cast<int>(q.x()) + dx, y = static_cast<int>(q.y()) + dy;
        if (x < 0 || y < 0 || x >= size || y >= size) continue;
        const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(size) +
                              static_cast<std::size_t>(x);
        if (q.z() < zbuf[i]) {
          zbuf[i] = q.z();
          img.pixels[i] = c;
        }
      }
    }
  }
  return img;
}

/// A depth image in grey (near = dark, over the image's depth range or 5 cm,
/// whichever is larger), no return = light blue.
inline Image render_depth(const DepthImage& depth) {
  Image img(depth.width, depth.height, {200, 220, 255});
  float lo = std::numeric_limits<float>::infinity(), hi = 0.0F;
  for (const float d : depth.depth) {
    if (d > 0.0F) {
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
  }
  const float span = std::max(hi - lo, 0.05F);  // at least 5 cm, so noise on a flat face stays grey
  for (std::size_t i = 0; i < depth.depth.size(); ++i) {
    if (depth.depth[i] > 0.0F) {
      const auto g = static_cast<std::uint8_t>(30.0F + 200.0F * (depth.depth[i] - lo) / span);
      img.pixels[i] = {g, g, g};
    }
  }
  return img;
}

/// Places images side by side (top-aligned) on a white canvas.
inline Image tile(const std::vector<Image>& images) {
  int w = 0, h = 0;
  for (const auto& im : images) {
    w += im.width;
    h = std::max(h, im.height);
  }
  Image out(w, h);
  int x0 = 0;
  for (const auto& im : images) {
    for (int y = 0; y < im.height; ++y) {
      for (int x = 0; x < im.width; ++x) {
        out.at(x0 + x, y) =
            im.pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(im.width) +
                      static_cast<std::size_t>(x)];
      }
    }
    x0 += im.width;
  }
  return out;
}

}  // namespace afford::scene::preview
