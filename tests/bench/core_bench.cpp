// Core benchmarks (Google Benchmark): one plant derivative, one full control step (RK4 sub-steps,
// controller, allocation, model operator), a 300 s paper scenario, and a check that stepping makes
// no heap allocation. Goals (issue 2): <= 0.5 us per derivative, a 300 s scenario in <= 10 ms.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "rovlab/core/kinematics.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"

// count every heap allocation of the process (malloc-backed replacements of the global operators)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

using namespace rovlab;

Scenario paper(const char* name, double duration) {
  nlohmann::json doc = io::Catalog::builtin().scenario_document(name);
  doc["duration"] = duration;
  return io::parse_scenario(doc);
}

// one evaluation of (1)-(2): eta_dot = J(eta) nu and nu_dot with current
void BM_PlantDerivative(benchmark::State& state) {
  const auto m = io::Catalog::builtin().vehicle("bluerov2_heavy");
  Vec6 eta, nu, tau;
  eta << 1, 2, 5, 0.05, -0.03, 0.7;
  nu << 0.3, 0.05, 0.01, 0.02, -0.01, 0.1;
  tau << 10, 2, -1, 0.1, 0.2, 0.5;
  const Vec3 v_c(0.05, 0.03, 0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(eta);
    benchmark::DoNotOptimize(nu);
    Vec6 deta, dnu;
    m->derivative(eta, nu, tau, v_c, deta, dnu);
    benchmark::DoNotOptimize(deta);
    benchmark::DoNotOptimize(dnu);
  }
}
BENCHMARK(BM_PlantDerivative);

// one control period: operator + controller (10) + allocation (3) + 4 RK4 sub-steps + record
void BM_ControlStep(benchmark::State& state) {
  const Scenario s = paper("paper_marks_inboard", 400);
  ModelOperator op(s.model_operator, s.controller.h);
  auto sim = std::make_unique<Simulation>(s, &op);
  for (int i = 0; i < 100; ++i) sim->step();  // warm-up
  const long before = g_allocations.load();
  std::int64_t steps = 0;
  for (auto _ : state) {
    if (sim->finished()) {
      state.PauseTiming();
      sim = std::make_unique<Simulation>(s, &op);
      state.ResumeTiming();
    }
    sim->step();
    ++steps;
  }
  state.counters["allocs_per_step"] = double(g_allocations.load() - before) / double(steps);
}
BENCHMARK(BM_ControlStep);

// a whole 300 s paper scenario with the model operator (3000 control steps)
void BM_PaperScenario300s(benchmark::State& state) {
  const Scenario s = paper("paper_marks_inboard", 300);
  for (auto _ : state) {
    ModelOperator op(s.model_operator, s.controller.h);
    Simulation sim(s, &op);
    benchmark::DoNotOptimize(sim.run());
  }
  state.SetLabel("300 s simulated per iteration");
}
BENCHMARK(BM_PaperScenario300s)->Unit(benchmark::kMillisecond);

// stepping makes no heap allocation once the simulation is built (fails the benchmark if it does)
void BM_StepAllocations(benchmark::State& state) {
  const Scenario s = paper("paper_random_external", 300);
  for (auto _ : state) {
    ModelOperator op(s.model_operator, s.controller.h);
    Simulation sim(s, &op);
    const long before = g_allocations.load();
    while (sim.step()) {
    }
    const long allocs = g_allocations.load() - before;
    state.counters["allocations"] = double(allocs);
    if (allocs != 0) state.SkipWithError("Simulation::step allocated on the heap");
  }
}
BENCHMARK(BM_StepAllocations)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
