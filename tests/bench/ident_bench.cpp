// Identification benchmarks (issue 3): three-mode time-domain identification of a 300 s run with
// the linear plant (goal <= 0.1 s) and with the full nonlinear loop (goal <= 2 s), and the
// frequency-domain fits (goal <= 0.05 s); the manual-control analysis of a 300 s three-mode run
// with forcing functions (issue 14, goal <= 0.2 s). The run is made once, outside the timed loop.
#include <benchmark/benchmark.h>

#include "manual_control_util.hpp"
#include "rovlab/core/ident/identify.hpp"
#include "rovlab/core/ident/manual_control.hpp"
#include "rovlab/io/documents.hpp"

namespace {

using namespace rovlab;
using namespace rovlab::ident;

struct Fixture {
  std::shared_ptr<const Scenario> scenario;
  std::unique_ptr<PreparedRun> run;
  PidParams truth;
};

// a 300 s run of a preset with the model operator (remnant 0.2 deg, standing in for a person)
const Fixture& fixture(const std::string& preset) {
  static std::map<std::string, Fixture> made;
  auto it = made.find(preset);
  if (it != made.end()) return it->second;
  Scenario s = io::parse_scenario(io::Catalog::builtin().scenario_document(preset));
  s.duration = 300.0;
  s.model_operator.remnant_std = 0.2;
  Fixture f;
  f.scenario = std::make_shared<const Scenario>(s);
  ModelOperator op(f.scenario->model_operator, f.scenario->controller.h);
  Simulation sim(*f.scenario, &op);
  sim.run();
  f.run = std::make_unique<PreparedRun>(prepare_run(sim.record(), setup_from_scenario(f.scenario)));
  f.truth = pid_from_operator(f.scenario->model_operator, f.scenario->video_delay);
  return made.emplace(preset, std::move(f)).first->second;
}

// the time-domain fit of the paper's marks run on a plant, the simulations it took as a counter
void time_domain(benchmark::State& state, Plant plant) {
  const Fixture& f = fixture("paper_marks_external");
  TimeDomainOptions o;
  o.base = f.truth;
  o.plant = plant;
  int evals = 0;
  for (auto _ : state) {
    const TimeDomainResult r = identify_time_domain(*f.run, o);
    evals = r.evaluations;
    benchmark::DoNotOptimize(r.pid.K_P);
  }
  state.counters["simulations"] = evals;
}

void BM_TimeDomainLinear(benchmark::State& state) { time_domain(state, Plant::kLinear); }
BENCHMARK(BM_TimeDomainLinear)->Unit(benchmark::kMillisecond);

void BM_TimeDomainNonlinear(benchmark::State& state) { time_domain(state, Plant::kNonlinear); }
BENCHMARK(BM_TimeDomainNonlinear)->Unit(benchmark::kMillisecond)->Iterations(2);

void frequency(benchmark::State& state, SpectrumFit fit, int starts) {
  const Fixture& f = fixture("paper_random_external");
  FrequencyOptions o;
  o.base = f.truth;
  o.fit = fit;
  o.optim.starts = starts;
  int evals = 0;
  for (auto _ : state) {
    const FrequencyResult r = identify_frequency_domain(*f.run, o);
    evals = r.evaluations;
    benchmark::DoNotOptimize(r.pid.K_P);
  }
  state.counters["simulations"] = evals;
}
void BM_FrequencyComplex(benchmark::State& state) { frequency(state, SpectrumFit::kComplex, 1); }
void BM_FrequencyMagnitudeMultiStart(benchmark::State& state) { frequency(state, SpectrumFit::kMagnitude, 8); }
BENCHMARK(BM_FrequencyComplex)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FrequencyMagnitudeMultiStart)->Unit(benchmark::kMillisecond);

// one closed-loop simulation of each plant (the unit of cost above)
void BM_LinearLoop300s(benchmark::State& state) {
  const Fixture& f = fixture("paper_marks_external");
  LinearLoop loop(*f.run);
  LoopData d;
  for (auto _ : state) {
    loop.simulate(f.truth, d);
    benchmark::DoNotOptimize(d.pose.back());
  }
}
BENCHMARK(BM_LinearLoop300s)->Unit(benchmark::kMicrosecond);

// a person's automatic job (issue 12): delays fitted in both domains, the three structures
// compared in the time domain (pid, pid+lag1, pid+lag2), the flags judged
void BM_PersonJobBothDomainsAuto(benchmark::State& state) {
  const Fixture& f = fixture("paper_random_external");
  IdentifyOptions o;
  o.base = f.truth;
  o.method = Method::kBoth;
  o.person = true;
  o.estimate_delays = true;
  o.structure = Structure::kAuto;
  int evaluations = 0;
  for (auto _ : state) {
    const IdentificationResult r = identify(*f.run, o);
    evaluations = r.time->evaluations + r.frequency_complex->evaluations + r.frequency_magnitude->evaluations;
    for (const auto& st : r.structures) evaluations += st.structure == Structure::kPid ? 0 : st.fit.evaluations;
    benchmark::DoNotOptimize(r.flags.size());
  }
  state.counters["simulations"] = evaluations;
}
BENCHMARK(BM_PersonJobBothDomainsAuto)->Unit(benchmark::kMillisecond)->Iterations(2);

// issue 14: the FRF, remnant, crossover, crossover model and both precision fits (frequency and
// time domain) of the three modes of a 300 s run (20 s run-in, 4 periods of 70 s, 10 sinusoids per
// mode up to 1.1 Hz) with the test's precision-model operator and a 0.5 deg remnant
void BM_ManualControl300s(benchmark::State& state) {
  static const test::mc::ForcedRun run = [] {
    test::mc::PrecisionTruth truth;
    truth.remnant_std = 0.5;
    test::mc::PrecisionOperator op(truth, 0.1);
    return test::mc::forced_run(test::mc::ForcingDesign{}, op);
  }();
  const ForcingSpec forcing = test::mc::forcing_spec(test::mc::ForcingDesign{});
  for (auto _ : state) {
    const ManualControlResult r = analyse_manual_control(run.run, forcing);
    benchmark::DoNotOptimize(r.modes.back().omega_c);
  }
}
BENCHMARK(BM_ManualControl300s)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
