// SPDX-License-Identifier: MIT
// Training frames apart from test frames (PipelineOptions::training_frames,
// docs/architecture.md §5.2): the test and the training candidates are
// simulated once, and each equals, pose, order and verdict, the candidates
// of its frames made and simulated directly; particles come from the
// training candidates; the grasp cache keeps the two sets apart.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "afford/perception/relations.hpp"
#include "afford/pipeline/cache.hpp"
#include "afford/pipeline/candidate_frames.hpp"
#include "afford/pipeline/object.hpp"
#include "afford/pipeline/pipeline.hpp"
#include "pipeline_fixture.hpp"

namespace frames_test {

/// PoseRuleSimulator with a share of grasps given no verdict (timeout, by
/// a predicate of the pose), so that dropping candidates is exercised.
struct DroppingSimulator {
  using object_type = facade_test::PoseRuleSimulator::object_type;
  facade_test::PoseRuleSimulator rule;
  [[nodiscard]] object_type prepare(const afford::TriangleMesh& mesh) const {
    return rule.prepare(mesh);
  }
  afford::GraspResult evaluate(const object_type& box, const afford::Grasp& g) {
    afford::GraspResult r = rule.evaluate(box, g);
    const double x = g.T_world_gripper.translation().x();
    if (std::fmod(std::abs(x) * 1000.0, 3.0) < 0.5) {
      r.outcome = afford::GraspOutcome::timeout;
      r.reason = "timeout";
    }
    return r;
  }
};

inline std::string describe_simulator(const DroppingSimulator& s) {
  return "dropping-" + facade_test::describe_simulator(s.rule);
}

template <class Cache = afford::NoCache>
using FramesPipeline = afford::Pipeline<facade_test::SampleSensor, DroppingSimulator, Cache>;

/// @p test test frames, @p training training frames (nullopt: the same).
inline afford::PipelineOptions options(std::size_t test, std::optional<std::size_t> training) {
  afford::PipelineOptions o;
  o.candidate_frames = test;
  o.training_frames = training;
  o.relations.max_pairs = 300;
  o.threads = 2;
  return o;
}

/// Two prepared box objects under @p o, simulated by @p sim.
inline std::vector<afford::PipelineObject> prepared(const afford::PipelineOptions& o,
                                                    const DroppingSimulator& sim = {}) {
  FramesPipeline<> p(facade_test::SampleSensor{}, sim, afford::NoCache{}, o);
  auto objects = afford::builtin_objects(afford::ObjectSet::box, 2, 1);
  p.prepare(objects);
  return objects;
}

/// Pose (bit for bit), template, surfling and verdict, grasp by grasp.
inline bool same_grasps(std::span<const afford::Grasp> a, std::span<const afford::Grasp> b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].T_world_gripper.matrix() != b[i].T_world_gripper.matrix() ||
        a[i].gripper != b[i].gripper || a[i].source != b[i].source ||
        a[i].outcome != b[i].outcome) {
      return false;
    }
  }
  return true;
}

}  // namespace frames_test

TEST_CASE("Candidate frames: a smaller draw is the first part of a larger one", "[pipeline]") {
  for (const std::size_t count : {1U, 7U, 60U}) {
    std::vector<std::vector<std::uint32_t>> draws;
    for (const std::size_t frames : {1U, 3U, 10U, 59U, 60U, 0U}) {
      afford::RandomStream rng(9, {0x63616e64ULL, count});
      draws.push_back(afford::draw_candidate_frames(count, frames, rng));
      CHECK(draws.back().size() == (frames == 0 ? count : std::min<std::size_t>(frames, count)));
      CHECK(std::is_sorted(draws.back().begin(), draws.back().end()));
    }
    for (std::size_t k = 1; k < draws.size(); ++k) {
      CHECK(afford::candidate_frames_subset(draws[k - 1], draws[k]));
    }
  }
}

TEST_CASE("Training frames: both candidate sets equal those made and simulated directly",
          "[pipeline]") {
  const auto test = frames_test::prepared(frames_test::options(4, std::nullopt));
  const auto every = frames_test::prepared(frames_test::options(0, std::nullopt));
  const auto two = frames_test::prepared(frames_test::options(2, std::nullopt));
  // Training on every frame (a superset of the test frames).
  const auto split = frames_test::prepared(frames_test::options(4, 0));
  // Training on fewer frames than the test objects (a subset).
  const auto fewer = frames_test::prepared(frames_test::options(4, 2));
  double chance = 0.0;
  for (std::size_t i = 0; i < split.size(); ++i) {
    INFO(split[i].name);
    REQUIRE(split[i].training_grasps.has_value());
    CHECK(frames_test::same_grasps(split[i].grasps, test[i].grasps));
    CHECK(split[i].dropped_grasps == test[i].dropped_grasps);
    CHECK(frames_test::same_grasps(split[i].training_candidates(), every[i].grasps));
    CHECK(frames_test::same_grasps(fewer[i].grasps, test[i].grasps));
    CHECK(frames_test::same_grasps(fewer[i].training_candidates(), two[i].grasps));
    // Not vacuous: candidates were dropped, both outcomes are present (over
    // the objects), and the training set is much larger than the test set.
    CHECK(test[i].dropped_grasps > 0);
    chance += every[i].random_chance();
    CHECK(split[i].training_candidates().size() > 5 * split[i].grasps.size());
    // Without training frames, or with the test frames: one set.
    CHECK_FALSE(test[i].training_grasps.has_value());
    CHECK(test[i].training_candidates().data() == test[i].grasps.data());
  }
  CHECK(chance > 0.0);
  CHECK(chance < static_cast<double>(split.size()));
  const auto same = frames_test::prepared(frames_test::options(4, 4));
  for (std::size_t i = 0; i < same.size(); ++i) {
    CHECK_FALSE(same[i].training_grasps.has_value());
    CHECK(frames_test::same_grasps(same[i].grasps, test[i].grasps));
  }
}

TEST_CASE("Training frames: simulated once, particles from the training candidates", "[pipeline]") {
  const frames_test::DroppingSimulator sim;
  const auto split = frames_test::prepared(frames_test::options(4, 0), sim);
  const frames_test::FramesPipeline<> every(facade_test::SampleSensor{}, sim, afford::NoCache{},
                                            frames_test::options(0, std::nullopt));
  std::size_t all = 0;
  for (auto o : split) all += every.candidates(o, 0).size();
  CHECK(sim.rule.calls->load() == all);  // every candidate once, the test ones included

  // Candidates the object's own draw does not hold (an object not sensed:
  // no surflings name the frames) are refused, not silently kept.
  auto bare = afford::builtin_objects(afford::ObjectSet::box, 2, 1);
  const std::span<const afford::Grasp> t = split[0].training_candidates();
  const frames_test::FramesPipeline<> pa(facade_test::SampleSensor{}, sim, afford::NoCache{},
                                         frames_test::options(4, 0));
  CHECK_THROWS_AS(
      pa.keep_candidates(bare[0], std::vector<afford::Grasp>(t.begin(), t.end()), false),
      afford::invalid_argument);

  auto a = split;
  auto b = frames_test::prepared(frames_test::options(0, std::nullopt));
  const frames_test::FramesPipeline<> pb(facade_test::SampleSensor{}, sim, afford::NoCache{},
                                         frames_test::options(0, std::nullopt));
  afford::LearnOptions learn;
  learn.particles_per_object = 2000;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto from_split = pa.particles<afford::U2>(a[i], 5, learn);
    const auto direct = pb.particles<afford::U2>(b[i], 5, learn);
    REQUIRE(from_split.size() == direct.size());
    CHECK_FALSE(from_split.empty());
    bool same = true;
    for (std::size_t k = 0; k < direct.size(); ++k) {
      same = same && from_split[k].position == direct[k].position &&
             from_split[k].evaluation == direct[k].evaluation &&
             from_split[k].action_index == direct[k].action_index;
    }
    CHECK(same);
  }
}

TEST_CASE("Training frames: the grasp cache keeps the test and the training sets apart",
          "[pipeline]") {
  const facade_test::TempDir dir("afford_test_training_frames");
  const auto run = [&](const afford::PipelineOptions& o) {
    const frames_test::DroppingSimulator sim;
    frames_test::FramesPipeline<afford::DirectoryCache> p(facade_test::SampleSensor{}, sim,
                                                          afford::DirectoryCache{dir.path, {}}, o);
    auto objects = afford::builtin_objects(afford::ObjectSet::box, 2, 1);
    p.prepare(objects);
    return std::make_pair(std::move(objects), sim.rule.calls->load());
  };
  const auto [test, test_calls] = run(frames_test::options(4, std::nullopt));
  CHECK(test_calls > 0);
  // The test frames' entry is no answer for the larger draw: it simulates.
  const auto [split, split_calls] = run(frames_test::options(4, 0));
  CHECK(split_calls > 4 * test_calls);
  const auto fresh = frames_test::prepared(frames_test::options(4, 0));
  for (std::size_t i = 0; i < split.size(); ++i) {
    CHECK_FALSE(split[i].grasps_from_cache);
    CHECK(frames_test::same_grasps(split[i].grasps, test[i].grasps));
    CHECK(frames_test::same_grasps(split[i].training_candidates(), fresh[i].training_candidates()));
  }
  // Each run again finds its own entry, with its own candidates.
  const auto [again, again_calls] = run(frames_test::options(4, 0));
  const auto [test_again, test_again_calls] = run(frames_test::options(4, std::nullopt));
  CHECK(again_calls == 0);
  CHECK(test_again_calls == 0);
  for (std::size_t i = 0; i < again.size(); ++i) {
    CHECK(again[i].grasps_from_cache);
    CHECK(frames_test::same_grasps(again[i].training_candidates(), fresh[i].training_candidates()));
    CHECK(frames_test::same_grasps(test_again[i].grasps, test[i].grasps));
    CHECK_FALSE(test_again[i].training_grasps.has_value());
  }
}
