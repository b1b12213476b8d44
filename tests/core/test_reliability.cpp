// SPDX-License-Identifier: MIT
// Reliability: outputs that respect the file system (links,
// devices, FIFOs, modes, owners, hard links, signals, stale temporaries,
// checks before work), inputs checked for meaning (particle CSV) and bounded
// (CSV, PLY, database readers refuse non-regular files), RFC 4180 quoting.
// Special files are made in a temporary folder (mknod needs root; those
// sections are skipped otherwise), never the real /dev nodes.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/csv.hpp"
#include "afford/core/input_file.hpp"
#include "afford/core/output_check.hpp"
#include "afford/core/temp_files.hpp"
#include "afford/geometry/ply_reader.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/detail/synthetic.hpp"
#include "afford/learning/particle_csv.hpp"
#include "afford/perception/relations.hpp"

namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("afford_test_reliability_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void put(const fs::path& p, const std::string& s) {
  afford::write_file_atomically(p, [&](std::ostream& o) { o << s; });
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no exception";
}

/// A character device node in @p dir (major 1: mem; 3 null, 5 zero, 7 full), or
/// empty when this process may not make one.
fs::path make_char_device(const fs::path& dir, const std::string& name, unsigned minor) {
  const fs::path p = dir / name;
  if (::mknod(p.c_str(), S_IFCHR | 0666, makedev(1, minor)) != 0) return {};
  return p;
}

std::size_t temporaries_in(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().find(".tmp") != std::string::npos) ++n;
  }
  return n;
}

const char* const csv_head = "object,gripper,x,y,z,qw,qx,qy,qz,E\n";

}  // namespace

TEST_CASE("atomic write follows a symbolic link and keeps it", "[core][reliability]") {
  const fs::path d = scratch("symlink");
  put(d / "target.csv", "old\n");
  fs::create_symlink("target.csv", d / "link.csv");
  fs::create_symlink("link.csv", d / "link2.csv");  // a chain
  put(d / "link2.csv", "new\n");
  CHECK(fs::is_symlink(d / "link.csv"));
  CHECK(fs::is_symlink(d / "link2.csv"));
  CHECK(slurp(d / "target.csv") == "new\n");
  // A dangling link gets its target created.
  fs::create_symlink("made.csv", d / "dangling.csv");
  put(d / "dangling.csv", "x");
  CHECK(fs::is_symlink(d / "dangling.csv"));
  CHECK(slurp(d / "made.csv") == "x");
  fs::create_symlink("loop_b", d / "loop_a");
  fs::create_symlink("loop_a", d / "loop_b");
  CHECK_THAT(message_of([&] { put(d / "loop_a", "x"); }),
             Catch::Contains("too many levels of symbolic links"));
  CHECK(temporaries_in(d) == 0);
}

TEST_CASE("atomic write to a device or FIFO writes into it, never replaces it",
          "[core][reliability]") {
  const fs::path d = scratch("special");
  // A FIFO: a reader gets the bytes, the FIFO stays a FIFO.
  const fs::path fifo = d / "fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0666) == 0);
  std::string got;
  std::thread reader([&] { got = slurp(fifo); });
  const afford::AtomicWriteReport r = afford::write_file_atomically(
      fifo, [](std::ostream& o) { o << "support,probability\n3,0.5\n"; });
  reader.join();
  CHECK(r.direct);
  CHECK(got == "support,probability\n3,0.5\n");
  CHECK(fs::is_fifo(fifo));
  // A character device node (what `--out /dev/null` is), made here.
  const fs::path null = make_char_device(d, "mynull", 3);
  if (null.empty()) {
    WARN("not root: device-node sections skipped");
  } else {
    afford::write_neighbourhoods_csv(null, std::vector<afford::Neighbourhood>{{2, 0.5}});
    CHECK(fs::is_character_file(null));
    CHECK_FALSE(fs::is_regular_file(null));  // still a device, not a 216-byte file
    const fs::path full = make_char_device(d, "myfull", 7);
    REQUIRE_FALSE(full.empty());
    // The reason of a failed write is named (ENOSPC), the device is kept.
    CHECK_THAT(message_of([&] { put(full, std::string(200000, 'x')); }),
               Catch::Contains("No space left on device"));
    CHECK(fs::is_character_file(full));
  }
  // A directory is refused.
  fs::create_directory(d / "dir");
  CHECK_THAT(message_of([&] { put(d / "dir", "x"); }), Catch::Contains("is a directory"));
  CHECK(temporaries_in(d) == 0);
}

TEST_CASE("atomic write keeps mode, hard links and owner of an existing file",
          "[core][reliability]") {
  const fs::path d = scratch("keep");
  const fs::path f = d / "db.apdb";
  put(f, "one");
  fs::permissions(f, fs::perms::owner_read | fs::perms::owner_write);
  auto r = afford::write_file_atomically(f, [](std::ostream& o) { o << "two"; });
  CHECK(slurp(f) == "two");
  CHECK((fs::status(f).permissions() & fs::perms::all) ==
        (fs::perms::owner_read | fs::perms::owner_write));
  CHECK(r.not_kept.empty());
  CHECK_FALSE(r.in_place);
  // Hard links: both names see the new content.
  fs::create_hard_link(f, d / "alias.apdb");
  r = afford::write_file_atomically(f, [](std::ostream& o) { o << "three"; });
  CHECK(r.in_place);
  CHECK(slurp(d / "alias.apdb") == "three");
  CHECK(fs::hard_link_count(f) == 2);
  CHECK((fs::status(f).permissions() & fs::perms::all) ==
        (fs::perms::owner_read | fs::perms::owner_write));
  // A failing producer leaves the linked file untouched.
  CHECK_THROWS(afford::write_file_atomically(f, [](std::ostream& o) {
    o << "partial";
    throw afford::io_error("producer failed");
  }));
  CHECK(slurp(d / "alias.apdb") == "three");
  // Owner and group (root can give them away; others cannot change them).
  const fs::path g = d / "owned.csv";
  put(g, "a");
  if (::geteuid() == 0 && ::chown(g.c_str(), 4321, 4322) == 0) {
    r = afford::write_file_atomically(g, [](std::ostream& o) { o << "b"; });
    struct stat st {};
    REQUIRE(::stat(g.c_str(), &st) == 0);
    CHECK(st.st_uid == 4321U);
    CHECK(st.st_gid == 4322U);
    CHECK(r.not_kept.empty());
    CHECK(slurp(g) == "b");
  }
  CHECK(temporaries_in(d) == 0);
}

TEST_CASE("temporaries are removed on SIGTERM and SIGINT, stale ones of dead processes later",
          "[core][reliability]") {
  const fs::path d = scratch("signal");
  put(d / "out.csv", "old");
  for (const int sig : {SIGTERM, SIGINT}) {
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {
      ::signal(SIGTERM, SIG_DFL);  // not the test framework's reporting handlers
      ::signal(SIGINT, SIG_DFL);
      // Interrupted in the middle of writing: the handler must remove the temporary.
      try {
        afford::write_file_atomically(d / "out.csv", [&](std::ostream& o) {
          o << std::string(100000, 'x');
          o.flush();
          ::kill(::getpid(), sig);
          ::pause();
        });
      } catch (...) {
      }
      ::_exit(0);
    }
    int status = 0;
    REQUIRE(::waitpid(child, &status, 0) == child);
    CHECK(WIFSIGNALED(status));
    if (WIFSIGNALED(status)) CHECK(WTERMSIG(status) == sig);
    CHECK(temporaries_in(d) == 0);
    CHECK(slurp(d / "out.csv") == "old");
  }
  // A temporary of a process that is gone (its name carries the pid) is
  // removed by the next write of that file; one of a live process is kept.
  const pid_t gone = ::fork();
  REQUIRE(gone >= 0);
  if (gone == 0) ::_exit(0);
  REQUIRE(::waitpid(gone, nullptr, 0) == gone);
  const std::string dead = ".out.csv.tmp" + std::to_string(gone) + "_0";
  const std::string live = ".out.csv.tmp" + std::to_string(::getppid()) + "_3";
  const std::string other = ".other.csv.tmp" + std::to_string(gone) + "_1";
  for (const auto& n : {dead, live, other}) {
    std::ofstream(d / n) << "left over";
  }
  put(d / "out.csv", "new");
  CHECK_FALSE(fs::exists(d / dead));
  CHECK(fs::exists(d / live));
  CHECK(fs::exists(d / other));  // another target's: only the directory sweep takes it
  CHECK(afford::remove_stale_temporaries(d) == 1);
  CHECK_FALSE(fs::exists(d / other));
  CHECK(fs::exists(d / live));
  CHECK(afford::temp_file_owner(".a.csv.tmp123_4") == 123);
  CHECK(afford::temp_file_owner(".a.csv.tmp123_4", "a.csv") == 123);
  CHECK(afford::temp_file_owner(".a.csv.tmp123_4", "b.csv") == 0);
  CHECK(afford::temp_file_owner("a.csv.tmp123_4") == 0);
  CHECK(afford::temp_file_owner(".a.csv.tmp_4") == 0);
  CHECK(afford::temp_file_owner(".a.csv.tmp12x_4") == 0);
  CHECK(afford::temp_file_owner(".a.csv.tmp123@node-7_4") == 123);
  CHECK(afford::temp_file_owner(".a.csv.tmp123@node-7_4", "a.csv") == 123);
  CHECK(afford::temp_file_owner(".a.csv.tmp@node-7_4") == 0);
  CHECK(afford::temp_file_owner(".a.csv.tmp123@_4") == 0);
  CHECK(afford::temp_file_host(".a.csv.tmp123@node-7_4") == "node-7");
  CHECK(afford::temp_file_host(".a.csv.tmp123_4").empty());
}

TEST_CASE("stale temporaries: only this host's are judged by their pid (shared file systems)",
          "[core][reliability]") {
  // On a cluster's shared file system, another host's writer has a pid that
  // means nothing here: its temporary must survive, however dead that pid
  // looks locally; this host's of a dead process goes.
  const fs::path d = scratch("hosts");
  const std::string& host = afford::temp_host();
  CHECK_FALSE(host.empty());
  CHECK(host.find_first_of("@_./") == std::string::npos);
  const std::string mine = afford::temp_file_name("out.csv", 7);
  CHECK(afford::temp_file_owner(mine, "out.csv") == static_cast<long>(::getpid()));
  CHECK(afford::temp_file_host(mine) == host);
  const pid_t gone = ::fork();
  REQUIRE(gone >= 0);
  if (gone == 0) ::_exit(0);
  REQUIRE(::waitpid(gone, nullptr, 0) == gone);
  const std::string pid = std::to_string(gone);
  const std::string here = ".out.csv.tmp" + pid + "@" + host + "_0";
  const std::string there = ".out.csv.tmp" + pid + "@" + host + "-other-node_0";
  for (const auto& n : {here, there}) std::ofstream(d / n) << "left over";
  put(d / "out.csv", "new");  // the write sweeps its target's stale temporaries
  CHECK_FALSE(fs::exists(d / here));
  CHECK(fs::exists(d / there));
  CHECK(afford::remove_stale_temporaries(d) == 0);
  CHECK(fs::exists(d / there));
  CHECK(slurp(d / "out.csv") == "new");
}

TEST_CASE("a temporary that cannot be made says why", "[core][reliability]") {
  const fs::path d = scratch("reason");
  // A target name that fits, but whose temporary name exceeds NAME_MAX.
  const fs::path f = d / std::string(250, 'n');
  CHECK_THAT(message_of([&] { put(f, "x"); }), Catch::Contains("cannot open temporary file") &&
                                                   Catch::Contains("File name too long"));
  CHECK_THAT(message_of([&] { put(d / "missing" / "x.csv", "x"); }),
             Catch::Contains("does not exist"));
}

TEST_CASE("check_output finds bad outputs before the work starts", "[core][reliability]") {
  const fs::path d = scratch("check");
  const fs::path in = d / "particles.csv";
  put(in, csv_head);
  CHECK_NOTHROW(afford::check_output(d / "new.csv", {in}));
  CHECK_THAT(message_of([&] { afford::check_output(in, {in}); }),
             Catch::Contains("output is the input file"));
  fs::create_symlink("particles.csv", d / "link.csv");
  CHECK_THAT(message_of([&] { afford::check_output(d / "link.csv", {in}); }),
             Catch::Contains("output is the input file"));
  fs::create_hard_link(in, d / "hard.csv");
  CHECK_THAT(message_of([&] { afford::check_output(d / "hard.csv", {in}); }),
             Catch::Contains("output is the input file"));
  const fs::path rel = fs::relative(in, fs::current_path());
  CHECK_THAT(message_of([&] { afford::check_output(rel, {in}); }),
             Catch::Contains("output is the input file"));
  CHECK_THAT(message_of([&] { afford::check_output(d / "nodir" / "x.csv"); }),
             Catch::Contains("does not exist"));
  CHECK_THAT(message_of([&] { afford::check_output(d); }), Catch::Contains("is a directory"));
  const fs::path fifo = d / "fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0666) == 0);
  CHECK_NOTHROW(afford::check_output(fifo, {in}));
  CHECK(afford::check_output_directory(d / "a" / "b").size() == 2);
  CHECK_THAT(message_of([&] { afford::check_output_directory(in); }),
             Catch::Contains("not a directory"));
  if (::geteuid() != 0) {
    fs::permissions(in, fs::perms::owner_read);
    CHECK_THAT(message_of([&] { afford::check_output(in); }), Catch::Contains("not writable"));
  }
}

namespace {
/// Runs @p f with the working directory @p dir, then restores it.
void in_directory(const fs::path& dir, const std::function<void()>& f) {
  const fs::path back = fs::current_path();
  fs::current_path(dir);
  try {
    f();
  } catch (...) {
    fs::current_path(back);
    throw;
  }
  fs::current_path(back);
}
}  // namespace

TEST_CASE("output folders are made as mkdir -p makes them, through no special file",
          "[core][reliability]") {
  const fs::path d = scratch("mkdir");
  // Relative, first component missing (the README's results/quick), a
  // trailing slash (eval/), one component, and deep absolute paths.
  in_directory(d, [] {
    CHECK(afford::check_output_directory("results/quick").size() == 2);
    afford::make_output_directory("results/quick");
    CHECK(fs::is_directory("results/quick"));
    CHECK(afford::check_output_directory("results/quick").empty());
    afford::make_output_directory("eval/");
    CHECK(fs::is_directory("eval"));
    afford::make_output_directory("./sub/e5");
    CHECK(fs::is_directory("sub/e5"));
    afford::make_output_directory("one");
    CHECK(fs::is_directory("one"));
  });
  afford::make_output_directory(d / "a" / "b" / "c" / "d");
  CHECK(fs::is_directory(d / "a" / "b" / "c" / "d"));
  afford::make_output_directory(d / "a" / "b");  // exists: nothing to do
  CHECK_THAT(message_of([] { afford::check_output_directory(""); }), Catch::Contains("empty"));
  // A component that is a file, a FIFO, a link to a file, a dangling link or
  // a link loop: refused by name, nothing created.
  put(d / "file", "x");
  CHECK_THAT(message_of([&] { afford::make_output_directory(d / "file" / "sub"); }),
             Catch::Contains("'" + (d / "file").string() + "' is a file, not a directory"));
  CHECK_THAT(message_of([&] { afford::make_output_directory(d / "file"); }),
             Catch::Contains("is a file, not a directory"));
  REQUIRE(::mkfifo((d / "fifo").c_str(), 0666) == 0);
  CHECK_THAT(message_of([&] { afford::make_output_directory(d / "fifo" / "x"); }),
             Catch::Contains("is a FIFO, not a directory"));
  fs::create_symlink("file", d / "to_file");
  CHECK_THAT(message_of([&] { afford::make_output_directory(d / "to_file" / "x"); }),
             Catch::Contains("is a symbolic link to a file, not a directory"));
  fs::create_symlink("nowhere", d / "dangling");
  CHECK_THAT(message_of([&] { afford::make_output_directory(d / "dangling" / "x"); }),
             Catch::Contains("is a dangling symbolic link"));
  CHECK_FALSE(fs::exists(d / "nowhere"));
  fs::create_symlink("loop_b", d / "loop_a");
  fs::create_symlink("loop_a", d / "loop_b");
  CHECK_THAT(message_of([&] { afford::make_output_directory(d / "loop_a"); }),
             Catch::Contains("is a symbolic link loop"));
  if (const fs::path dev = make_char_device(d, "null", 3); !dev.empty()) {
    CHECK_THAT(message_of([&] { afford::make_output_directory(dev / "x"); }),
               Catch::Contains("is a device, not a directory"));
  }
  // A link to a folder is followed (results/ on another disk).
  fs::create_directories(d / "disk");
  fs::create_directory_symlink("disk", d / "linked");
  afford::make_output_directory(d / "linked" / "run");
  CHECK(fs::is_directory(d / "disk" / "run"));
  if (::geteuid() != 0) {
    fs::create_directories(d / "locked");
    fs::permissions(d / "locked", fs::perms::owner_read | fs::perms::owner_exec);
    CHECK_THAT(message_of([&] { afford::check_output_directory(d / "locked" / "x" / "y"); }),
               Catch::Contains("cannot create the output folder in"));
    fs::permissions(d / "locked", fs::perms::owner_all);
  }
}

TEST_CASE("an output that is an input is found by file identity", "[core][reliability]") {
  const fs::path d = scratch("identity");
  fs::create_directories(d / "meshes");
  put(d / "meshes" / "mug.obj", "v 0 0 0\n");
  const fs::path mug = d / "meshes" / "mug.obj";
  using afford::find_output_input_clash;
  CHECK_FALSE(find_output_input_clash({d / "meshes" / "new.obj"}, {mug}));
  CHECK_FALSE(find_output_input_clash({d / "out.csv"}, {mug, d / "missing.obj"}));
  const auto same = find_output_input_clash({d / "meshes" / "." / "mug.obj"}, {mug});
  REQUIRE(same);
  CHECK(same->input == mug);
  fs::create_symlink(mug, d / "link.obj");
  CHECK(find_output_input_clash({d / "link.obj"}, {mug}));
  CHECK(find_output_input_clash({mug}, {d / "link.obj"}));  // an input given by its link
  fs::create_hard_link(mug, d / "hard.obj");
  CHECK(find_output_input_clash({d / "out.csv", d / "hard.obj"}, {mug})->output == d / "hard.obj");
  in_directory(d, [&] { CHECK(find_output_input_clash({"meshes/mug.obj"}, {mug})); });
}

TEST_CASE("check_distinct_outputs finds two outputs that are one file", "[core][reliability]") {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / ("afford_distinct_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d / "sub");
  CHECK_NOTHROW(afford::check_distinct_outputs({d / "a.db", d / "b.csv"}));
  // The same new file spelled two ways: refused before either exists.
  CHECK_THROWS_WITH(afford::check_distinct_outputs({d / "a.db", d / "sub" / ".." / "a.db"}),
                    Catch::Contains("choose different outputs"));
  std::ofstream(d / "a.db") << "x";
  fs::create_symlink(d / "a.db", d / "link.db");
  fs::create_hard_link(d / "a.db", d / "hard.db");
  CHECK_THROWS(afford::check_distinct_outputs({d / "a.db", d / "link.db"}));
  CHECK_THROWS(afford::check_distinct_outputs({d / "hard.db", d / "a.db"}));
  fs::remove_all(d);
}

TEST_CASE("particle CSV values are checked for meaning", "[core][reliability][csv]") {
  using R = afford::U1;
  using afford::PoseAction;
  const fs::path d = scratch("meaning");
  const fs::path f = d / "p.csv";
  auto read_row = [&](const std::string& row) {
    put(f, std::string(csv_head) + "0,1,0.01,0.02,0.03,1,0,0,0,1\n" + row + "\n");
    return message_of([&] { (void)afford::read_particles_csv<R, PoseAction>(f); });
  };
  CHECK_THAT(read_row("0,1,0.01,0.02,0.03,1,0,0,0,2"),
             Catch::Contains("p.csv:3: field 'E' (column 10): must be in [0, 1], got 2"));
  CHECK_THAT(read_row("0,1,0.01,0.02,0.03,1,0,0,0,-0.5"), Catch::Contains("field 'E'"));
  CHECK_THAT(
      read_row("0,1,0.01,0.02,0.03,0,0,0,0,1"),
      Catch::Contains("p.csv:3: field 'qw' (column 6): quaternion (qw, qx, qy, qz) is zero"));
  CHECK_THAT(read_row("0,1,1e308,0.02,0.03,1,0,0,0,1"),
             Catch::Contains("p.csv:3: field 'x' (column 3): must be finite with |value| <= 1000"));
  CHECK_THAT(read_row("0,-1,0.01,0.02,0.03,1,0,0,0,1"),
             Catch::Contains("field 'gripper' (column 2): unknown action kind -1"));
  CHECK_THAT(read_row("0,7,0.01,0.02,0.03,1,0,0,0,1"),
             Catch::Contains("unknown action kind 7, known kinds are 0..1"));
  // A quaternion that is not unit but not zero is normalised; a unit one
  // (as other tools write them, 10 digits) is kept exactly as written.
  put(f, std::string(csv_head) + "0,1,0.01,0.02,0.03,2,0,0,0,1\n" +
             "0,0,0.01,0.02,0.03,0.7071067812,0,0.7071067812,0,0\n");
  const auto ps = afford::read_particles_csv<R, PoseAction>(f);
  REQUIRE(ps.size() == 2);
  CHECK(ps[0].rotation.w() == 1.0);
  CHECK(ps[1].rotation.w() == 0.7071067812);
  // Parameters within their kind's range.
  using R2 = afford::U2;
  put(f, "object,gripper,x,y,z,qw,qx,qy,qz,a1,a2,a3,d1,E\n0,1,0,0,0,1,0,0,0,0.5,0.5,9,0.05,1\n");
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<R2, PoseAction>(f); }),
             Catch::Contains("field 'a3' (column 12): must be in"));
  put(f, "object,gripper,x,y,z,qw,qx,qy,qz,a1,a2,a3,d1,E\n0,1,0,0,0,1,0,0,0,0.5,0.5,1,-0.05,1\n");
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<R2, PoseAction>(f); }),
             Catch::Contains("field 'd1' (column 13)"));
}

TEST_CASE("readers refuse non-regular files and bound lines and size", "[core][reliability]") {
  using R = afford::U1;
  using afford::PoseAction;
  using DB = afford::ActionPerceptionDB<R, PoseAction>;
  const fs::path d = scratch("bounded");
  const fs::path fifo = d / "fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0666) == 0);  // never opened: refused by stat alone
  std::vector<fs::path> specials{fifo, d};
  const fs::path zero = make_char_device(d, "myzero", 5);
  if (!zero.empty()) specials.push_back(zero);
  for (const fs::path& p : specials) {
    CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<R, PoseAction>(p); }),
               Catch::Contains(p.string() + ": cannot read"));
    CHECK_THAT(message_of([&] { (void)afford::particle_csv_parameter_names(p); }),
               Catch::Contains("cannot read"));
    CHECK_THAT(message_of([&] { (void)afford::read_neighbourhoods_csv(p); }),
               Catch::Contains("cannot read"));
    CHECK_THAT(message_of([&] { (void)afford::read_point_cloud_ply(p); }),
               Catch::Contains("cannot read"));
    CHECK_THAT(message_of([&] { (void)DB::load(p); }), Catch::Contains("cannot read"));
    CHECK_THAT(message_of([&] { (void)afford::read_database_header(p); }),
               Catch::Contains("cannot read"));
  }
  // A line without end, and a file over the size limit.
  const fs::path f = d / "long.csv";
  put(f, std::string(csv_head) + std::string(3000, '1'));
  afford::InputLimits small;
  small.max_line = 1024;
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<R, PoseAction>(f, small); }),
             Catch::Contains("long.csv:2: line longer than 1024 bytes"));
  small.max_line = 1U << 20;
  small.max_bytes = 1000;
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<R, PoseAction>(f, small); }),
             Catch::Contains("more than the limit of 1000"));
  CHECK_THAT(message_of([&] { (void)afford::read_particles_csv<R, PoseAction>(d / "none"); }),
             Catch::Contains("none: cannot open for reading: No such file"));
}

TEST_CASE("csv_field quotes per RFC 4180", "[core][reliability][csv]") {
  CHECK(afford::csv_field("box_03") == "box_03");
  CHECK(afford::csv_field("") == "");
  CHECK(afford::csv_field("0.25") == "0.25");
  CHECK(afford::csv_field("a,b\"q.obj") == "\"a,b\"\"q.obj\"");
  CHECK(afford::csv_field("two\nlines") == "\"two\nlines\"");
  CHECK(afford::csv_field("cr\r") == "\"cr\r\"");
  CHECK(afford::csv_field(" padded") == "\" padded\"");
  CHECK_FALSE(afford::csv_needs_quotes("plain name.obj"));
}

TEST_CASE("split_csv_record reads back what csv_field writes", "[core][reliability][csv]") {
  const std::vector<std::string> fields{"box_03", "", "0.25", "a,b\"q.obj", " padded"};
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    line += (i == 0 ? "" : ",") + afford::csv_field(fields[i]);
  }
  const auto back = afford::split_csv_record(line + "\r");
  REQUIRE(back.has_value());
  CHECK(*back == fields);
  CHECK_FALSE(afford::split_csv_record("a,\"open").has_value());
}
