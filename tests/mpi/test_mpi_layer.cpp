// SPDX-License-Identifier: MIT
// The CLI's MPI layer as one rank (built without MPI, as every test binary
// is): byte blobs carry doubles bit for bit, grasps and particles survive the
// round trip unchanged, and spread() is the plain loop (task order,
// exceptions unchanged). The 2-rank behaviour is tested through the afford
// binary under mpirun (tests/mpi/mpi_run.sh).
#include <bit>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "afford/perception/relations.hpp"
#include "mpi/bytes.hpp"
#include "mpi/learn.hpp"
#include "mpi/ranks.hpp"
#include "mpi/spread.hpp"

namespace mpi = afford::cli::mpi;

TEST_CASE("MPI byte blobs: values come back bit for bit, a short blob is an error", "[mpi]") {
  const std::vector<double> values{0.0,
                                   -0.0,
                                   1.0 / 3.0,
                                   -1e-308,
                                   5e-324,
                                   std::numeric_limits<double>::infinity(),
                                   std::numeric_limits<double>::quiet_NaN()};
  mpi::ByteWriter w;
  for (const double v : values) w.f64(v);
  w.u64(0xfedcba9876543210ULL).i64(-42).str("object 'a,b'\n");
  const std::string bytes = w.take();
  mpi::ByteReader r(bytes);
  for (const double v : values) {
    CHECK(std::bit_cast<std::uint64_t>(r.f64()) == std::bit_cast<std::uint64_t>(v));
  }
  CHECK(r.u64() == 0xfedcba9876543210ULL);
  CHECK(r.i64() == -42);
  CHECK(r.str() == "object 'a,b'\n");
  CHECK(r.done());
  mpi::ByteReader cut(std::string_view(bytes).substr(0, 12));
  (void)cut.f64();
  CHECK_THROWS_AS(cut.f64(), afford::io_error);
}

TEST_CASE("MPI blobs of grasps and particles are exact", "[mpi]") {
  afford::Grasp g;
  g.T_world_gripper = Eigen::Translation3d(0.1, -0.2, 1.0 / 7.0) *
                      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized());
  g.gripper = afford::GripperTemplate::top;
  g.outcome = afford::GraspOutcome::slipped;
  g.source = 77;
  afford::Particle<afford::U2, afford::Grasp> p;
  for (Eigen::Index j = 0; j < p.parameters.size(); ++j) {
    p.parameters[j] = 0.1 * static_cast<double>(j) + 1e-17;
  }
  p.position = Eigen::Vector3d(1.0 / 3.0, -0.0, 2.5);
  p.rotation = Eigen::Quaterniond(0.5, -0.5, 0.5, 0.5);
  p.kind = 1;
  p.evaluation = 1.0;
  p.relation_index = 12;
  p.action_index = 34;
  p.object = -5;
  mpi::ByteWriter w;
  mpi::write_grasp(w, g);
  mpi::write_particle<afford::U2>(w, p);
  const std::string bytes = w.take();
  mpi::ByteReader r(bytes);
  const afford::Grasp g2 = mpi::read_grasp(r);
  const auto p2 = mpi::read_particle<afford::U2>(r);
  CHECK(r.done());
  CHECK(g2.T_world_gripper.matrix() == g.T_world_gripper.matrix());
  CHECK(g2.gripper == g.gripper);
  CHECK(g2.outcome == g.outcome);
  CHECK(g2.source == g.source);
  CHECK(p2.parameters == p.parameters);
  CHECK(p2.position == p.position);
  CHECK(std::signbit(p2.position.y()));
  CHECK(p2.rotation.coeffs() == p.rotation.coeffs());
  CHECK(p2.kind == p.kind);
  CHECK(p2.evaluation == p.evaluation);
  CHECK(p2.relation_index == p.relation_index);
  CHECK(p2.action_index == p.action_index);
  CHECK(p2.object == p.object);
}

TEST_CASE("MPI session without mpirun: one rank; spread() is the plain loop", "[mpi]") {
  const mpi::Ranks& ranks = mpi::world();
  CHECK(ranks.rank() == 0);
  CHECK(ranks.size() == 1);
  CHECK(ranks.root());
  CHECK_FALSE(ranks.distributed());
  CHECK(ranks.gather("x") == std::vector<std::string>{"x"});
  CHECK(mpi::owner(5, 2) == 1);
  CHECK(mpi::owner(4, 4) == 0);
  for (const unsigned threads : {1U, 3U}) {
    std::vector<std::size_t> seen;
    const auto out = mpi::spread(
        ranks, 6, [](std::size_t i) { return "task " + std::to_string(i); },
        [](std::size_t i) { return std::string(i, 'a'); },
        [&](std::size_t i, std::size_t done, std::size_t of) {
          seen.push_back(i);
          CHECK(of == 6);
          CHECK(done == seen.size());
        },
        threads);
    REQUIRE(out.size() == 6);
    for (std::size_t i = 0; i < 6; ++i) CHECK(out[i] == std::string(i, 'a'));
    CHECK(seen.size() == 6);
  }
  // One rank: a task's exception reaches the caller unchanged.
  CHECK_THROWS_AS(mpi::spread(
                      ranks, 3, [](std::size_t) { return std::string("x"); },
                      [](std::size_t i) -> std::string {
                        if (i == 1) throw afford::invalid_argument("bad mesh");
                        return "ok";
                      },
                      [](std::size_t, std::size_t, std::size_t) {}),
                  afford::invalid_argument);
}
