// The ray casters against a brute-force loop over every segment and circle: random worlds, the
// shipped scenarios, rays from cell boundaries, axis-aligned rays, grazing hits, hits at the
// range limit. Deterministic (seeded), no timing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/drivers/sim/geometry.h"
#include "server/drivers/sim/ray_caster.h"
#include "server/drivers/sim/rng.h"
#include "server/drivers/sim/scenario.h"
#include "server/drivers/sim/simulator.h"

namespace magnav::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kCell = 3.0;  // the simulator's grid

// How many worlds / fans: 1 in the full test (label sim), less in the sanitizer build's copy.
#ifndef MAGNAV_RAY_TEST_SCALE
#define MAGNAV_RAY_TEST_SCALE 1.0
#endif
int scaled(int n) { return std::max(1, static_cast<int>(n * MAGNAV_RAY_TEST_SCALE)); }

struct World {
  std::vector<Segment> segs;
  std::vector<CircleObstacle> circles;
  Vec2 lo = Vec2::Zero(), hi = Vec2::Zero();  // grid box (geometry + margin)
  RayCaster caster;
  void build(double margin) {
    Vec2 a(kInf, kInf), b(-kInf, -kInf);
    for (const Segment& s : segs) {
      a = a.cwiseMin(s.a).cwiseMin(s.b);
      b = b.cwiseMax(s.a).cwiseMax(s.b);
    }
    for (const auto& c : circles) {
      a = a.cwiseMin(c.center - Vec2::Constant(c.radius_m));
      b = b.cwiseMax(c.center + Vec2::Constant(c.radius_m));
    }
    lo = a - Vec2::Constant(margin);
    hi = b + Vec2::Constant(margin);
    caster = RayCaster(segs, circles, kCell, lo, hi);
  }
};

double brute(const World& w, const Vec2& o, const Vec2& d, double max_range) {
  double best = kInf;
  for (const Segment& s : w.segs) best = std::min(best, ray_segment(o, d, s.a, s.b));
  for (const auto& c : w.circles) best = std::min(best, ray_circle(o, d, c.center, c.radius_m));
  return best <= max_range ? best : kInf;
}

// Directions exactly as the simulator computes them: the beam angle rotated by the heading.
std::vector<Vec2> fan_dirs(double heading, double angle_min, double inc, int n) {
  std::vector<Vec2> dirs(static_cast<std::size_t>(n));
  const double c = std::cos(heading), s = std::sin(heading);
  for (int i = 0; i < n; ++i) {
    const double a = angle_min + i * inc;
    const double bc = std::cos(a), bs = std::sin(a);
    dirs[static_cast<std::size_t>(i)] = Vec2(c * bc - s * bs, s * bc + c * bs);
  }
  return dirs;
}

// Casts the fan [first, last] with initial z values z0 and checks every beam against the brute
// force (and the grid traversal of cast()). Returns the number of beams that hit something.
int check_fan(const World& w, const Vec2& o, double heading, double angle_min, double inc, int n,
              int first, int last, double max_range, const std::vector<double>& z0,
              const std::vector<Vec2>* dirs_override = nullptr) {
  const std::vector<Vec2> dirs = dirs_override ? *dirs_override : fan_dirs(heading, angle_min, inc, n);
  std::vector<double> z = z0;
  w.caster.cast_fan(o, heading, angle_min, inc, first, last, dirs.data(), max_range, z.data());
  int hits = 0;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (i < first || i > last) {
      EXPECT_EQ(z[k], z0[k]) << "beam " << i << " outside the fan was written";
      continue;
    }
    const double ref = brute(w, o, dirs[k], max_range);
    const double want = std::min(z0[k], ref);
    // The same arithmetic on the same candidates: the values are identical, not just close.
    EXPECT_EQ(z[k], want) << "fan beam " << i << " from (" << o.x() << ", " << o.y() << ") dir ("
                          << dirs[k].x() << ", " << dirs[k].y() << ") heading " << heading
                          << " max " << max_range << " diff " << z[k] - want;
    EXPECT_TRUE(z[k] == want || std::abs(z[k] - want) <= 1e-9);
    const double grid = w.caster.cast(o, dirs[k], max_range);
    EXPECT_EQ(grid, ref) << "grid beam " << i << " from (" << o.x() << ", " << o.y() << ")";
    if (std::isfinite(ref)) ++hits;
  }
  return hits;
}

World random_world(Rng& rng, double size) {
  World w;
  const int nseg = static_cast<int>(rng.uniform(5, 60));
  for (int i = 0; i < nseg; ++i) {
    const Vec2 a(rng.uniform(0, size), rng.uniform(0, size));
    const double kind = rng.uniform();
    Vec2 b;
    if (kind < 0.2) {  // axis-aligned, often on the 3 m grid lines
      const double len = rng.uniform(-15, 15);
      const Vec2 g = rng.uniform() < 0.5 ? Vec2(std::round(a.x() / kCell) * kCell, a.y()) : a;
      w.segs.push_back({g, g + Vec2(0, len)});
      continue;
    } else if (kind < 0.35) {  // a closed box (a bicycle, a building)
      Box bx;
      bx.center = a;
      bx.heading_rad = rng.uniform(-M_PI, M_PI);
      bx.length_m = rng.uniform(0.3, 12);
      bx.width_m = rng.uniform(0.3, 8);
      const auto c = box_corners(bx);
      for (std::size_t k = 0; k < 4; ++k) w.segs.push_back({c[k], c[(k + 1) % 4]});
      continue;
    } else if (kind < 0.4) {  // degenerate: a point
      b = a;
    } else {
      const double ang = rng.uniform(-M_PI, M_PI), len = rng.uniform(0.05, 40);
      b = a + len * Vec2(std::cos(ang), std::sin(ang));
    }
    w.segs.push_back({a, b});
  }
  const int nc = static_cast<int>(rng.uniform(0, 40));
  for (int i = 0; i < nc; ++i) {
    w.circles.push_back({Vec2(rng.uniform(0, size), rng.uniform(0, size)), rng.uniform(0.01, 2.0)});
  }
  return w;
}

TEST(RayCaster, ApproxAtan2ErrorIsBelowItsBound) {
  double worst = 0;
  for (int i = 0; i <= 400000; ++i) {
    const double a = -M_PI + 2 * M_PI * i / 400000.0;
    for (const double r : {1e-9, 1.0, 37.0}) {
      const double y = r * std::sin(a), x = r * std::cos(a);
      worst = std::max(worst, std::abs(wrap_angle(approx_atan2(y, x) - std::atan2(y, x))));
    }
  }
  EXPECT_LT(worst, 1.2e-5);  // the fan's slack is 2e-4 rad
  EXPECT_EQ(approx_atan2(0, 0), 0.0);
}

TEST(RayCaster, FanEqualsBruteForceInRandomWorlds) {
  Rng rng(20261213, 1);
  int hits = 0, rays = 0;
  for (int world = 0; world < scaled(200); ++world) {
    const double size = rng.uniform(5, 80);
    World w = random_world(rng, size);
    w.build(rng.uniform(1, 35));
    for (int k = 0; k < 12; ++k) {
      Vec2 o(rng.uniform(-3, size + 3), rng.uniform(-3, size + 3));
      const double pick = rng.uniform();
      if (pick < 0.25) {  // exactly on a 3 m cell corner / edge, and on a 10 m fan-grid line
        o = w.lo + kCell * Vec2(std::floor((o - w.lo).x() / kCell), std::floor((o - w.lo).y() / kCell));
      } else if (pick < 0.35) {
        o.x() = w.lo.x() + 10.0 * std::floor((o.x() - w.lo.x()) / 10.0);
      } else if (pick < 0.45 && !w.segs.empty()) {  // on a segment's end point or on the segment
        const Segment& s = w.segs[static_cast<std::size_t>(rng.uniform() * w.segs.size()) % w.segs.size()];
        o = rng.uniform() < 0.5 ? s.a : Vec2(0.5 * (s.a + s.b));
      }
      const int n = 1 + static_cast<int>(rng.uniform(0, 1081));
      const double fov = rng.uniform() < 0.3 ? 2 * M_PI * (n - 1) / n : rng.uniform(0.01, 1.5 * M_PI);
      const double inc = n > 1 ? fov / (n - 1) : 0.01;
      const double angle_min = rng.uniform(-M_PI, M_PI);
      const double heading = rng.uniform(-4 * M_PI, 4 * M_PI);
      const int first = static_cast<int>(rng.uniform(0, n / 3.0));
      const int last = n - 1 - static_cast<int>(rng.uniform(0, n / 3.0));
      const double max_range = rng.uniform() < 0.2 ? kInf : rng.uniform(0.5, 60);
      std::vector<double> z0(static_cast<std::size_t>(n), kInf);
      if (rng.uniform() < 0.3) {  // seeded with moving things
        for (double& v : z0) v = rng.uniform() < 0.3 ? rng.uniform(0, 40) : kInf;
      }
      hits += check_fan(w, o, heading, angle_min, inc, n, first, last, max_range, z0);
      rays += last - first + 1;
    }
  }
  EXPECT_GT(rays, scaled(400000));
  EXPECT_GT(hits, rays / 5);
  std::printf("random worlds: %d rays, %d hits\n", rays, hits);
}

// The moving things (a short list, no grid, no range limit) the same way.
TEST(RayCaster, FanOverItemListEqualsBruteForce) {
  Rng rng(4242, 3);
  int rays = 0;
  for (int trial = 0; trial < scaled(300); ++trial) {
    World w = random_world(rng, rng.uniform(3, 50));
    const Vec2 o(rng.uniform(-5, 55), rng.uniform(-5, 55));
    const int n = 1 + static_cast<int>(rng.uniform(0, 1081));
    const double inc = n > 1 ? rng.uniform(0.01, 2 * M_PI) / (n - 1) : 0.01;
    const double angle_min = rng.uniform(-M_PI, M_PI), heading = rng.uniform(-M_PI, M_PI);
    const double max_range = rng.uniform() < 0.5 ? kInf : rng.uniform(1, 40);
    const std::vector<Vec2> dirs = fan_dirs(heading, angle_min, inc, n);
    std::vector<double> z(static_cast<std::size_t>(n), kInf);
    cast_fan_items(o, heading, angle_min, inc, 0, n - 1, dirs.data(), w.segs.data(), w.segs.size(),
                   w.circles.data(), w.circles.size(), max_range, z.data());
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      EXPECT_EQ(z[k], brute(w, o, dirs[k], max_range)) << "beam " << i << " trial " << trial;
    }
    rays += n;
  }
  EXPECT_GT(rays, scaled(100000));
}

// The simulator's footprint fan (simulator_lidar.cc, cast_centres_and_edges): the beam centres
// and their left edges (each centre direction turned by -inc / 2) cast as one fan of half steps
// give, per ray, the same doubles as the two fans cast apart, for the static grid and for the
// moving things' item list.
TEST(RayCaster, HalfStepFanEqualsTheCentreAndEdgeFans) {
  Rng rng(1812, 5);
  int rays = 0;
  for (int trial = 0; trial < scaled(60); ++trial) {
    World w = random_world(rng, rng.uniform(5, 60));
    w.build(35);
    const Vec2 o(rng.uniform(-3, 63), rng.uniform(-3, 63));
    const int n = 1081, lo = static_cast<int>(rng.uniform(0, 300)), hi = n - 2 - static_cast<int>(rng.uniform(0, 300));
    const double inc = 1.5 * M_PI / (n - 1), angle_min = -0.75 * M_PI;
    const double heading = rng.uniform(-M_PI, M_PI), max_range = rng.uniform() < 0.2 ? kInf : rng.uniform(2, 40);
    const std::vector<Vec2> centre = fan_dirs(heading, angle_min, inc, n);
    const double co = std::cos(-0.5 * inc), so = std::sin(-0.5 * inc);
    std::vector<Vec2> edge(static_cast<std::size_t>(n)), half(static_cast<std::size_t>(2 * n + 2));
    for (int i = 0; i < n; ++i) {
      const Vec2& d = centre[static_cast<std::size_t>(i)];
      edge[static_cast<std::size_t>(i)] = Vec2(co * d.x() - so * d.y(), so * d.x() + co * d.y());
      half[static_cast<std::size_t>(2 * i)] = edge[static_cast<std::size_t>(i)];
      half[static_cast<std::size_t>(2 * i + 1)] = d;
    }
    for (int moving = 0; moving < 2; ++moving) {
      auto cast = [&](double amin, double step, int first, int last, const Vec2* dirs, double* z) {
        if (moving) {
          cast_fan_items(o, heading, amin, step, first, last, dirs, w.segs.data(), w.segs.size(),
                         w.circles.data(), w.circles.size(), max_range, z);
        } else {
          w.caster.cast_fan(o, heading, amin, step, first, last, dirs, max_range, z);
        }
      };
      std::vector<double> zc(static_cast<std::size_t>(n), kInf), ze(zc), zh(half.size(), kInf);
      cast(angle_min, inc, lo, hi, centre.data(), zc.data());
      cast(angle_min - 0.5 * inc, inc, lo, hi + 1, edge.data(), ze.data());
      cast(angle_min - 0.5 * inc, 0.5 * inc, 2 * lo, 2 * (hi + 1), half.data(), zh.data());
      for (int i = lo; i <= hi + 1; ++i) {
        const auto k = static_cast<std::size_t>(i);
        EXPECT_EQ(zh[2 * k], ze[k]) << "edge " << i << " trial " << trial << " moving " << moving;
        if (i <= hi) {
          EXPECT_EQ(zh[2 * k + 1], zc[k]) << "centre " << i << " trial " << trial << " moving " << moving;
        }
      }
      rays += 2 * (hi - lo) + 3;
    }
  }
  EXPECT_GT(rays, scaled(60) * 2000);
}

// A fan a micro-radian wide (beam indices of far items overflow int before clamping) and a fan
// winding three and a half times round (each direction several times).
TEST(RayCaster, VeryFineAndMultiTurnFans) {
  Rng rng(99, 4);
  for (int trial = 0; trial < scaled(40); ++trial) {
    World w = random_world(rng, 40);
    w.build(35);
    const Vec2 o(rng.uniform(0, 40), rng.uniform(0, 40));
    const double heading = rng.uniform(-M_PI, M_PI), angle_min = rng.uniform(-M_PI, M_PI);
    const bool fine = trial % 2 == 0;
    const int n = fine ? 1000 : 1081;
    const double inc = fine ? 1e-9 : 0.02;
    std::vector<double> z0(static_cast<std::size_t>(n), kInf);
    check_fan(w, o, heading, angle_min, inc, n, 0, n - 1, 30.0, z0);
  }
}

// Rays along the grid axes from cell corners, along walls lying on grid lines.
TEST(RayCaster, AxisAlignedRaysFromCellBoundaries) {
  World w;
  for (int i = 0; i <= 6; ++i) {
    w.segs.push_back({Vec2(3.0 * i, 0), Vec2(3.0 * i, 9)});   // on vertical grid lines
    w.segs.push_back({Vec2(0, 1.5 * i), Vec2(18, 1.5 * i)});  // on and between horizontal ones
  }
  w.circles.push_back({Vec2(9, 9), 1.5});
  w.build(10);
  // Exact axis directions and diagonals (within 1e-16 of the nominal bearings).
  std::vector<Vec2> dirs = {Vec2(1, 0), Vec2(M_SQRT1_2, M_SQRT1_2), Vec2(0, 1),
                            Vec2(-M_SQRT1_2, M_SQRT1_2), Vec2(-1, 0), Vec2(-M_SQRT1_2, -M_SQRT1_2),
                            Vec2(0, -1), Vec2(M_SQRT1_2, -M_SQRT1_2)};
  int hits = 0;
  for (double x = -3; x <= 21; x += 1.5) {
    for (double y = -3; y <= 12; y += 1.5) {
      const Vec2 o(x, y);
      for (const double max_range : {2.9999999999, 3.0, 30.0}) {
        std::vector<double> z0(8, kInf);
        hits += check_fan(w, o, 0.0, 0.0, M_PI / 4, 8, 0, 7, max_range, z0, &dirs);
      }
    }
  }
  EXPECT_GT(hits, 1000);
}

// Beams through segment end points and tangent to circles; hits at exactly the range limit.
TEST(RayCaster, GrazingHitsAndTheRangeLimit) {
  Rng rng(77, 2);
  const int n = 1081;
  const double inc = 1.5 * M_PI / (n - 1), angle_min = -0.75 * M_PI;
  for (int trial = 0; trial < scaled(60); ++trial) {
    const Vec2 o(rng.uniform(-20, 20), rng.uniform(-20, 20));
    const double heading = rng.uniform(-M_PI, M_PI);
    const std::vector<Vec2> dirs = fan_dirs(heading, angle_min, inc, n);
    const double max_range = 30.0;
    World w;
    for (int k = 0; k < 40; ++k) {
      const auto i = static_cast<std::size_t>(rng.uniform(0, n));
      const Vec2& d = dirs[i];
      const Vec2 nrm(-d.y(), d.x());
      const double t = rng.uniform() < 0.3 ? max_range * (1 + rng.uniform(-1e-12, 1e-12))
                                           : rng.uniform(0.1, 35);
      const Vec2 p = o + t * d;
      switch (k % 4) {
        case 0:  // end point on the beam
          w.segs.push_back({p, p + rng.uniform(0.1, 5) * Vec2(std::cos(k), std::sin(k))});
          break;
        case 1:  // perpendicular through the beam, at t (range limit cases)
          w.segs.push_back({p - 0.3 * nrm, p + 0.3 * nrm});
          break;
        case 2: {  // tangent circle
          const double r = rng.uniform(0.01, 1.0);
          w.circles.push_back({p + r * nrm, r});
          break;
        }
        case 3:  // along the beam (parallel, collinear)
          w.segs.push_back({p, p + rng.uniform(0.1, 3) * d});
          break;
      }
    }
    w.build(35);
    std::vector<double> z0(static_cast<std::size_t>(n), kInf);
    check_fan(w, o, heading, angle_min, inc, n, 180, 900, max_range, z0, &dirs);
  }
}

// The shipped worlds, their geometry built as the simulator builds it, the LIDAR's own fan, at
// places along the desired path (and off it), every day.
TEST(RayCaster, FanEqualsBruteForceOnShippedScenarios) {
  int rays = 0;
  for (const char* name : {"campus", "tour", "small"}) {
    auto sc = load_scenario_file(std::string(MAGNAV_SOURCE_DIR) + "/config/scenarios/" + name + ".json");
    for (const auto& day : sc->days) {
      World w;
      for (const auto& wl : sc->walls) {
        for (std::size_t i = 1; i < wl.size(); ++i) w.segs.push_back({wl[i - 1], wl[i]});
      }
      for (const auto& b : sc->buildings) {
        for (std::size_t i = 0; i < b.size(); ++i) w.segs.push_back({b[i], b[(i + 1) % b.size()]});
      }
      for (const auto& g : sc->bicycle_groups) {
        for (const Box& b : bicycles_on_day(g, day.day)) {
          const auto c = box_corners(b);
          for (std::size_t i = 0; i < 4; ++i) w.segs.push_back({c[i], c[(i + 1) % 4]});
        }
      }
      w.circles = sc->circles;
      w.build(sc->lidar.range_max_m + 5.0);
      const LidarSpec& L = sc->lidar;
      const double angle_min = -0.5 * L.fov_rad, inc = L.fov_rad / (L.beams - 1);
      int first = L.beams, last = -1;
      for (int i = 0; i < L.beams; ++i) {
        if (std::abs(angle_min + i * inc) <= 0.5 * L.usable_fov_rad + 1e-9) {
          first = std::min(first, i);
          last = i;
        }
      }
      PathLine line(sc->desired_path);
      Rng rng(static_cast<std::uint64_t>(day.day) + 11, stream_id(name));
      for (double s = 0; s < line.length(); s += line.length() / scaled(40)) {
        const Vec2 p = line.point(s) + Vec2(rng.uniform(-1, 1), rng.uniform(-1, 1));
        const double heading = line.heading(s) + rng.uniform(-0.5, 0.5);
        std::vector<double> z0(static_cast<std::size_t>(L.beams), kInf);
        check_fan(w, p, heading, angle_min, inc, L.beams, first, last, L.range_max_m, z0);
        rays += last - first + 1;
      }
    }
  }
  EXPECT_GT(rays, scaled(100000));
  std::printf("shipped scenarios: %d rays\n", rays);
}

}  // namespace
}  // namespace magnav::sim
