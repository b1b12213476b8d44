// SPDX-License-Identifier: MIT
// Learning I/O: the ActionPerceptionDB file (round trip, refusals) and the
// particle / neighbourhood CSV files.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "afford/learning/database.hpp"
#include "afford/learning/detail/synthetic.hpp"
#include "afford/learning/neighbourhood.hpp"
#include "afford/learning/particle_csv.hpp"
#include "afford/perception/relations.hpp"

namespace {

namespace fs = std::filesystem;
using afford::Particle;
using afford::PoseAction;

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / "afford_test_learning_io";
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream o(p, std::ios::binary);
  o << s;
}

template <class R>
afford::ActionPerceptionDB<R, PoseAction> small_db(std::size_t n) {
  auto ps = afford::detail::synthetic_particles<R, PoseAction>(n, 77);
  const auto t = afford::Scott{1.5}.thresholds<R, PoseAction>(ps);
  auto ev = afford::analyse<R, PoseAction>(ps, t);
  return afford::ActionPerceptionDB<R, PoseAction>(std::move(ps), std::move(ev), t);
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const afford::io_error& e) {
    return e.what();
  }
  return "no io_error";
}

}  // namespace

TEMPLATE_TEST_CASE("database save/load round trip", "[learning][database][io]", afford::U1,
                   afford::U2, afford::U2Boundary) {
  using R = TestType;
  const auto db = small_db<R>(600);
  const fs::path path = temp_dir() / (std::string(afford::relation_traits<R>::name) + ".apdb");
  db.save(path);
  const auto back = afford::ActionPerceptionDB<R, PoseAction>::load(path);
  REQUIRE(back.size() == db.size());
  CHECK(back.thresholds() == db.thresholds());
  for (std::size_t i = 0; i < db.size(); ++i) {
    const auto& a = db.particles()[i];
    const auto& b = back.particles()[i];
    CHECK(a.position == b.position);
    CHECK(a.rotation.coeffs() == b.rotation.coeffs());
    CHECK(a.parameters == b.parameters);
    CHECK(a.kind == b.kind);
    CHECK(a.evaluation == b.evaluation);
    CHECK(a.relation_index == b.relation_index);
    CHECK(a.object == b.object);
    CHECK(db.evaluations()[i].support == back.evaluations()[i].support);
    CHECK(db.evaluations()[i].probability == back.evaluations()[i].probability);
    CHECK(db.query(a).support == back.query(a).support);
  }
  CHECK(back.to_bytes() == db.to_bytes());
  // No temporary files left behind by the atomic write.
  for (const auto& e : fs::directory_iterator(temp_dir())) {
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
  }
}

TEST_CASE("database refuses wrong type, version, truncation, corruption",
          "[learning][database][io]") {
  using R = afford::U2Boundary;
  const auto db = small_db<R>(300);
  const std::string bytes = db.to_bytes();
  using DB = afford::ActionPerceptionDB<R, PoseAction>;
  using DB2 = afford::ActionPerceptionDB<afford::U2, PoseAction>;
  using DBk = afford::ActionPerceptionDB<afford::U2BoundaryKnown, PoseAction>;
  CHECK(message_of([&] { (void)DB::from_bytes(bytes, "f"); }) == "no io_error");
  CHECK_THAT(message_of([&] { (void)DB2::from_bytes(bytes, "f.apdb"); }),
             Catch::Contains("relation 'U2_beta', expected 'U2'"));
  CHECK_THAT(message_of([&] { (void)DBk::from_bytes(bytes, "f.apdb"); }),
             Catch::Contains("expected 'U2_bhat'"));
  std::string v = bytes;
  v[8] = 3;
  CHECK_THAT(message_of([&] { (void)DB::from_bytes(v, "f.apdb"); }), Catch::Contains("version 3"));
  CHECK_THAT(
      message_of([&] { (void)DB::from_bytes(bytes.substr(0, bytes.size() - 100), "f.apdb"); }),
      Catch::Contains("truncated"));
  CHECK_THAT(message_of([&] { (void)DB::from_bytes(bytes.substr(0, 20), "f.apdb"); }),
             Catch::Contains("truncated"));
  CHECK_THAT(message_of([&] { (void)DB::from_bytes(bytes + "xx", "f.apdb"); }),
             Catch::Contains("unexpected bytes"));
  std::string c = bytes;
  c[c.size() / 2] = static_cast<char>(c[c.size() / 2] ^ 0x10);
  CHECK_THAT(message_of([&] { (void)DB::from_bytes(c, "f.apdb"); }), Catch::Contains("checksum"));
  CHECK_THAT(message_of([&] { (void)DB::from_bytes("PNG....", "f.apdb"); }),
             Catch::Contains("bad magic"));
  CHECK_THAT(message_of([&] { (void)DB::load(temp_dir() / "missing.apdb"); }),
             Catch::Contains("cannot open"));
  // Every truncation is refused, never a crash.
  for (std::size_t n = 0; n < bytes.size(); n += 97) {
    CHECK_THROWS_AS(DB::from_bytes(bytes.substr(0, n), "f"), afford::io_error);
  }
}

TEST_CASE("database metadata: saved, loaded, read from the header alone; version 1 still loads",
          "[learning][database][io]") {
  using R = afford::U2;
  using DB = afford::ActionPerceptionDB<R, PoseAction>;
  auto db = small_db<R>(200);
  CHECK(db.metadata().empty());
  const std::string text = "relation=U2\nsigma=15\nlocality_radius=0.12\nnote=set=open\n";
  db.set_metadata(text);
  const fs::path path = temp_dir() / "meta.apdb";
  db.save(path);
  const auto back = DB::load(path);
  CHECK(back.metadata() == text);
  CHECK(back.to_bytes() == db.to_bytes());
  const afford::DatabaseHeader h = afford::read_database_header(path);
  CHECK(h.version == DB::format_version);
  CHECK(h.relation == "U2");
  CHECK(h.parameters == afford::relation_traits<R>::parameter_count);
  CHECK(h.metadata == text);

  // A version-1 file is the same bytes without the metadata field.
  const std::string v2 = db.to_bytes();
  const std::size_t K = afford::relation_traits<R>::parameter_count;
  const std::size_t at = 8 + 4 + 4 + 2 + 4 + K + 4 + 8 * afford::distance_dimension<R>;
  std::string v1 = v2.substr(0, at) + v2.substr(at + 4 + text.size());
  v1[8] = 1;
  const auto* d = reinterpret_cast<const unsigned char*>(v1.data());
  const std::uint64_t sum = afford::fnv1a64(d, v1.size() - 8);
  for (std::size_t i = 0; i < 8; ++i) {
    v1[v1.size() - 8 + i] = static_cast<char>(static_cast<unsigned char>(sum >> (8 * i)));
  }
  const auto old = DB::from_bytes(v1, "v1.apdb");
  CHECK(old.metadata().empty());
  REQUIRE(old.size() == db.size());
  CHECK(old.particles()[7].position == db.particles()[7].position);
  CHECK(old.evaluations()[7].support == db.evaluations()[7].support);
  CHECK(afford::parse_database_header(v1, "v1.apdb").metadata.empty());
  CHECK(afford::parse_database_header(v1, "v1.apdb").relation == "U2");

  // Too much metadata is refused when set and when read.
  CHECK_THROWS_AS(db.set_metadata(std::string(DB::max_metadata_size + 1, 'x')),
                  afford::invalid_argument);
  std::string big = v2;
  big[at + 3] = 0x7f;  // metadata length ≈ 2 GiB
  CHECK_THAT(message_of([&] { (void)DB::from_bytes(big, "big.apdb"); }),
             Catch::Contains("metadata length"));
  CHECK_THAT(message_of([&] { (void)afford::parse_database_header(big, "big.apdb"); }),
             Catch::Contains("metadata length"));
  CHECK_THAT(message_of([&] { (void)afford::parse_database_header(v2.substr(0, at + 6), "t"); }),
             Catch::Contains("truncated"));
  CHECK_THAT(message_of([&] { (void)afford::read_database_header(temp_dir() / "none.apdb"); }),
             Catch::Contains("cannot open"));
}

TEST_CASE("particle CSV round trip and errors", "[learning][csv]") {
  using R = afford::U2Boundary;
  const auto ps = afford::detail::synthetic_particles<R, PoseAction>(300, 5);
  const fs::path p = temp_dir() / "p.csv";
  afford::write_particles_csv<R, PoseAction>(p, ps);
  CHECK(afford::particle_csv_parameter_names(p) ==
        std::vector<std::string>{"a1", "a2", "a3", "a4", "d1"});
  const auto back = afford::read_particles_csv<R, PoseAction>(p);
  REQUIRE(back.size() == ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i) {
    CHECK(back[i].position == ps[i].position);
    CHECK(back[i].rotation.coeffs() == ps[i].rotation.coeffs());
    CHECK(back[i].parameters == ps[i].parameters);
    CHECK(back[i].kind == ps[i].kind);
    CHECK(back[i].object == ps[i].object);
    CHECK(back[i].evaluation == ps[i].evaluation);
  }
  // Analysis output: write and read back.
  const auto t = afford::Scott{1.8}.thresholds<R, PoseAction>(back);
  const auto res = afford::analyse<R, PoseAction>(back, t);
  const fs::path s = temp_dir() / "s.csv";
  afford::write_neighbourhoods_csv(s, res);
  const auto rs = afford::read_neighbourhoods_csv(s);
  REQUIRE(rs.size() == res.size());
  for (std::size_t i = 0; i < rs.size(); ++i) {
    CHECK(rs[i].support == res[i].support);
    CHECK(rs[i].probability == res[i].probability);
  }
  // The peer format (10 significant digits, U1 header) reads too.
  const fs::path u1 = temp_dir() / "u1.csv";
  write_text(u1,
             "object,gripper,x,y,z,qw,qx,qy,qz,E\n"
             "0,1,0.01,0.02,0.03,0.7071067812,0,0.7071067812,0,1\n\n"
             "2,0,-0.01,0.02,0.03,-0.5,0.5,0.5,0.5,0\r\n");
  const auto u = afford::read_particles_csv<afford::U1, PoseAction>(u1);
  REQUIRE(u.size() == 2);
  CHECK(u[1].object == 2);
  CHECK(u[1].rotation.w() == -0.5);
  CHECK(u[0].evaluation == 1.0);
  // Errors name file, line and column.
  const fs::path bad = temp_dir() / "bad.csv";
  write_text(bad, "object,gripper,x,y,z,qw,qx,qy,qz,E\n0,1,0.01,abc,0.03,1,0,0,0,1\n");
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<afford::U1, PoseAction>(bad); }),
             Catch::Contains("bad.csv:2: field 'y' (column 4)"));
  write_text(bad, "object,gripper,x,y,z,qw,qx,qy,qz,E\n0,1,0.01,0.02,0.03,1,0,0,0\n");
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<afford::U1, PoseAction>(bad); }),
             Catch::Contains("bad.csv:2: 9 columns"));
  write_text(bad, "object,gripper,x,y,z,qw,qx,qy,qz,E\n0.5,1,0.01,0.02,0.03,1,0,0,0,1\n");
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<afford::U1, PoseAction>(bad); }),
             Catch::Contains("field 'object'"));
  write_text(bad, "object,gripper,x,y,z,qw,qx,qy,qz,E\n0,1,nan,0.02,0.03,1,0,0,0,1\n");
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<afford::U1, PoseAction>(bad); }),
             Catch::Contains("not a finite number"));
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<afford::U2, PoseAction>(u1); }),
             Catch::Contains("relation U2 wants 'a1,a2,a3,d1'"));
  write_text(bad, "object,gripper,x,y,z,qw,qx,qz,qy,E\n");
  CHECK_THAT(message_of([&] { (void)afford::particle_csv_parameter_names(bad); }),
             Catch::Contains("header column 8"));
  CHECK_THAT(
      message_of([&] { (void)afford::particle_csv_parameter_names(temp_dir() / "nope.csv"); }),
      Catch::Contains("cannot open"));
}
