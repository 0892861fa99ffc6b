#pragma once
// The elastic path of a static run with bond failure: its equilibria before the first break,
// kept for the runs after it on the same specimen and model whose bonds differ in their
// strengths only (a sweep of strength draws on one specimen, docs/static-fracture.md, "Strength
// draws on one specimen"). Up to its first break such a run solves exactly what the first one
// solved: the strengths enter only the failure ratios, never the equilibrium. A solve whose
// committed state (state_hash: positions, histories, supports; no strength, which is a
// parameter), increment and levels are those of a kept one takes its displacements instead, to
// the bit; the run's failure ratios are its own. The caller shares a path only among runs whose
// configs differ in their strengths alone (app/sweep_command.cpp); the state's hash guards the
// rest.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "quasi_static/newton.hpp"

namespace flexdem::quasi_static {

class ElasticPath {
 public:
  struct Step {
    std::uint64_t from_state = 0;  // state_hash of the committed state the solve started from
    int increment = 0;
    double from = 0, to = 0;       // the levels it was solved from and to
    std::vector<double> q;         // [6 n] the equilibrium's displacements from the committed state
    NewtonResult result;           // its statistics (the evaluation not kept)
  };
  /// The kept solve of increment k from `from` to `to` that started from a committed state with
  /// hash from_state, or null.
  const Step* find(std::uint64_t from_state, int k, double from, double to) const {
    for (const Step& s : steps_)
      if (s.from_state == from_state && s.increment == k && s.from == from && s.to == to) return &s;
    return nullptr;
  }
  /// Keeps a solve (one already kept is not kept twice).
  void add(Step s) {
    if (find(s.from_state, s.increment, s.from, s.to)) return;
    s.result.last = Evaluation{};
    steps_.push_back(std::move(s));
  }
  std::size_t size() const { return steps_.size(); }

 private:
  std::vector<Step> steps_;
};

}  // namespace flexdem::quasi_static
