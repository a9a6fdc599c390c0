// Flies the paper's team (the installed scenarios/paper.yaml) with cotrans' controller in
// this program's own loop: commands held over each control period on the plant's
// integrator, the controller as model + data. Exit 0 when (11)-(13) held at every period.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <cotrans/control/controller_model.h>
#include <cotrans/control/simulator_bridge.h>
#include <cotrans/filter_clock.h>
#include <cotrans/integrate.h>
#include <cotrans/plant.h>
#include <io/scenario_yaml.h>

int main(int argc, char** argv) {
  using namespace cotrans;
  Scenario s;
  if (argc != 2) return std::fprintf(stderr, "usage: embed SCENARIO.yaml\n"), 2;
  if (auto e = io::load_scenario_file(argv[1], s)) return std::fprintf(stderr, "%s\n", e->to_string().c_str()), 2;
  const int N = s.model.num_uavs();
  Status st;
  const auto ctl = Controller::create(s.controller, known_parameters(s.model), s.simulation.control_rate, &st);
  const auto gen = ReferenceGenerator::create(s.reference, formation_geometry(s.model), s.constraints, nullptr);
  if (!ctl || !gen) return std::fprintf(stderr, "cannot set up: %s\n", st.to_string().c_str()), 2;
  ControllerData data(*ctl);
  FilterClock clock(*gen);
  Integrator plant(s.model, s.integrator);
  State x = make_initial_state(s.model, s.initial);
  PlantWorkspace ws(s.model);
  resolve_cable_impulses(s.model, x, ws);
  Measurement meas(N);
  PlantInput u(N);
  ReferenceSample ref = gen->make_sample();
  measure(s.model, x, meas);
  if (!data.reset(*ctl, meas).ok() || !clock.start(0.0, nullptr)) return 1;
  const double Tc = ctl->control_period();
  double worst = 0.0;  // the largest d / Omega of (11)-(13) over the flight
  for (long k = 0; k < std::lround(s.duration / Tc); ++k) {
    x.t = k * Tc;
    const FormationLoad load = formation_load(*ctl, data, x.t);  // the formation's lean (C14)
    if (!gen->sample(x.t, ref, nullptr, clock.state_at(x.t), &load)) return 1;
    measure(s.model, x, meas);
    if (st = controller_step(*ctl, data, x.t, meas, ref); !st.ok())
      return std::fprintf(stderr, "t = %g s: %s\n", x.t, st.to_string().c_str()), 1;
    const ControllerOutput& o = data.output;
    worst = std::max({worst, o.d_eL / ref.Omega_dHL(0), o.d_ei.maxCoeff() / ref.Omega_dHi(0),
                      o.d_eij.maxCoeff() / ref.Omega_Hij(0), -o.d_eij.minCoeff() / ref.Omega_Wij(0)});
    u.thrust = o.F;
    u.torque = o.tau;
    if (!plant.advance(x, u, (k + 1) * Tc) || !clock.advance((k + 1) * Tc, nullptr)) return 1;
  }
  std::printf("embed: %d quadrotors, %.1f s in our own loop, worst d/Omega %.3f: %s\n", N,
              s.duration, worst, worst < 1.0 ? "every constraint held" : "CROSSED");
  return worst < 1.0 ? 0 : 1;
}
