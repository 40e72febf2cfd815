// SPDX-License-Identifier: MIT
// gridshield_simulate: a time-domain run of any supported PSS/E case (RAW + DYR) with scheduled
// branch trips, recloses and load steps -> DIR/trajectory.csv, and the real-time factor.
//
//   gridshield_simulate --raw FILE --dyr FILE --trip-branch 7,8,1@1 --duration 20 --out DIR
//                       [--loads z|p|i|zip:PP,PI,QP,QI]
// Without --raw and --dyr the embedded NPCC 140-bus case is simulated (docs/plant.md#programs).
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"
#include "trajectory_csv.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {

void usage() {
  std::cout
      << "usage: gridshield_simulate [--raw FILE --dyr FILE] [events] [options]\n"
         "  --raw FILE, --dyr FILE   the case (PSS/E RAW rev 32/33 and its DYR); both or neither\n"
         "                 (neither: the embedded NPCC 140-bus case)\n"
         "events (repeatable; bus numbers as in the RAW file; at the first step at or after T s):\n"
         "  --trip-branch FROM,TO,CKT@T    take the branch FROM-TO circuit CKT out of service\n"
         "  --close-branch FROM,TO,CKT@T   put it back in service\n"
         "  --load-step BUS,MW[,MVAR]@T    add load at BUS (MW, Mvar at the initial voltage,\n"
         "                 split by the load model as the case's loads are)\n"
         "options:\n"
         "  --duration S   simulated time, s (default 20)\n"
         "  --h H          integration step, s, in [1/120, 1/30] dividing 0.1 (default 1/120)\n"
         "  --dt-out S     output interval of the CSV, s (default 0.01; linear interpolation)\n"
         "  --loads M      load model in the time domain, shares of each bus load at its initial\n"
         "                 voltage (docs/plant.md#network-and-loads): z constant impedance\n"
         "                 (default), p constant power, i constant current, or zip:PP,PI,QP,QI\n"
         "                 (shares of P at constant power and current, the same for Q; the rest\n"
         "                 constant impedance). Constant power degrades below 0.7 p.u., constant\n"
         "                 current below 0.5 p.u.\n"
         "  --out DIR      output folder (default .): DIR/trajectory.csv with columns t,\n"
         "                 omega_<bus>_<id> (p.u.), delta_<bus>_<id> (rad), f_coi_hz, v_<bus>\n"
         "                 (p.u.), every unit and bus; DIR/trajectory.png with gnuplot\n"
         "Prints the wall and CPU time of the integration and the real-time factor (simulated s /\n"
         "wall s).\n";
}

// One event as given on the command line, resolved against the network later.
struct EventArg {
  std::string option, text;  // for messages: "--trip-branch", "7,8,1@1"
  dynamics::EventKind kind;
  std::vector<std::string> fields;  // before '@'
  double t_s = 0.0;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t k = s.find(sep, start);
    out.push_back(s.substr(start, k == std::string::npos ? std::string::npos : k - start));
    if (k == std::string::npos) return out;
    start = k + 1;
  }
}

// A number of an argument, or a ConfigError naming the argument.
double number(const EventArg& e, const std::string& s, const char* what) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size() || !std::isfinite(v))
    throw ConfigError(e.option + " " + e.text + ": " + what + " '" + s + "' is not a number");
  return v;
}

EventArg parse_event(const std::string& option, const std::string& text, dynamics::EventKind kind) {
  EventArg e{option, text, kind, {}, 0.0};
  const std::size_t at = text.rfind('@');
  if (at == std::string::npos)
    throw ConfigError(option + " " + text + ": expected ...@T (the event time in s)");
  e.fields = split(text.substr(0, at), ',');
  e.t_s = number(e, text.substr(at + 1), "time");
  const bool branch = kind != dynamics::EventKind::load_step;
  if (branch ? e.fields.size() != 3 : (e.fields.size() < 2 || e.fields.size() > 3))
    throw ConfigError(option + " " + text + ": expected " +
                      (branch ? "FROM,TO,CKT@T" : "BUS,MW[,MVAR]@T"));
  return e;
}

int bus_number(const EventArg& e, const std::string& s) {
  const double v = number(e, s, "bus");
  if (v != std::floor(v)) throw ConfigError(e.option + " " + e.text + ": bus '" + s + "'");
  return static_cast<int>(v);
}

// The event on the plant's network, or a ConfigError naming the argument and what is missing.
dynamics::Event resolve(const EventArg& e, const Network& net) {
  dynamics::Event ev;
  ev.t_s = e.t_s;
  ev.kind = e.kind;
  if (e.kind == dynamics::EventKind::load_step) {
    const int b = bus_number(e, e.fields[0]);
    ev.index = net.bus_index(b);
    if (ev.index < 0)
      throw ConfigError(e.option + " " + e.text + ": no bus " + std::to_string(b) + " in " +
                        net.source);
    ev.p_mw = number(e, e.fields[1], "MW");
    ev.q_mvar = e.fields.size() > 2 ? number(e, e.fields[2], "Mvar") : 0.0;
    return ev;
  }
  const int from = bus_number(e, e.fields[0]), to = bus_number(e, e.fields[1]);
  const std::string& ckt = e.fields[2];
  if (ckt.empty()) throw ConfigError(e.option + " " + e.text + ": empty circuit id");
  ev.index = net.find_branch(from, to, ckt);
  if (ev.index < 0)
    throw ConfigError(e.option + " " + e.text + ": no branch " + std::to_string(from) + "-" +
                      std::to_string(to) + " circuit '" + ckt + "' in " + net.source);
  return ev;
}

// The load model of --loads (z, p, i or zip:PP,PI,QP,QI), or a ConfigError naming it.
dynamics::LoadModel parse_loads(const std::string& s) {
  dynamics::LoadModel m;
  if (s == "z") return m;
  if (s == "p" || s == "i") {
    (s == "p" ? m.p_power : m.p_current) = 1.0;
    (s == "p" ? m.q_power : m.q_current) = 1.0;
    return m;
  }
  const EventArg e{"--loads", s, dynamics::EventKind::load_step, {}, 0.0};
  if (s.rfind("zip:", 0) != 0)
    throw ConfigError("--loads " + s + ": expected z, p, i or zip:PP,PI,QP,QI");
  const std::vector<std::string> f = split(s.substr(4), ',');
  if (f.size() != 4) throw ConfigError("--loads " + s + ": expected zip:PP,PI,QP,QI (4 shares)");
  m.p_power = number(e, f[0], "share");
  m.p_current = number(e, f[1], "share");
  m.q_power = number(e, f[2], "share");
  m.q_current = number(e, f[3], "share");
  m.validate("--loads " + s + ": LoadModel");
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  std::string raw_path, dyr_path, out_dir = ".";
  double duration = 20.0, dt_out = 0.01;
  PsseDynamicPlantConfig cfg;
  cfg.h_s = 1.0 / 120.0;
  std::vector<EventArg> events;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw ConfigError("missing value after " + a);
        return argv[++i];
      };
      auto value = [&](const char* what) {
        const std::string s = next();
        EventArg e{a, s, dynamics::EventKind::load_step, {}, 0.0};
        return number(e, s, what);
      };
      if (a == "--help" || a == "-h") {
        usage();
        return 0;
      } else if (a == "--raw") {
        raw_path = next();
      } else if (a == "--dyr") {
        dyr_path = next();
      } else if (a == "--trip-branch") {
        events.push_back(parse_event(a, next(), dynamics::EventKind::branch_trip));
      } else if (a == "--close-branch") {
        events.push_back(parse_event(a, next(), dynamics::EventKind::branch_close));
      } else if (a == "--load-step") {
        events.push_back(parse_event(a, next(), dynamics::EventKind::load_step));
      } else if (a == "--duration") {
        duration = value("duration");
      } else if (a == "--h") {
        cfg.h_s = value("step");
      } else if (a == "--dt-out") {
        dt_out = value("interval");
      } else if (a == "--out") {
        out_dir = next();
      } else if (a == "--loads") {
        cfg.loads = parse_loads(next());
      } else {
        std::cerr << "unknown option " << a << " (try --help)\n";
        return 2;
      }
    }
    if (raw_path.empty() != dyr_path.empty())
      throw ConfigError("give both --raw and --dyr, or neither (the embedded NPCC case)");
    if (!(duration > 0.0) || !(dt_out > 0.0))
      throw ConfigError("--duration and --dt-out must be positive");
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
  try {
    if (!cfg.loads.all_impedance()) {  // load-step buses join the reduction (those without load)
      const Network net0 = raw_path.empty() ? npcc140_network() : make_network(read_raw(raw_path));
      for (const EventArg& e : events)
        if (e.kind == dynamics::EventKind::load_step)
          cfg.loads.extra_buses.push_back(resolve(e, net0).index);
    }
    const auto t0 = std::chrono::steady_clock::now();
    std::unique_ptr<PsseDynamicPlant> made;
    if (raw_path.empty())
      made = std::make_unique<PsseDynamicPlant>(
          npcc140_network(), npcc140_raw_case(),
          parse_dyr(npcc140_dyr_text(), "embedded:models/npcc140/npcc_full.dyr"), cfg);
    else
      made = std::make_unique<PsseDynamicPlant>(raw_path, dyr_path, cfg);
    PsseDynamicPlant& plant = *made;
    const Network& net = plant.network();
    const double t_setup =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "case " << (raw_path.empty() ? "embedded NPCC 140-bus" : raw_path) << ": "
              << plant.n_bus() << " buses, " << plant.n_branch() << " branches, " << plant.n_unit()
              << " units, " << plant.n_area() << " areas, " << plant.dae().n_states()
              << " states; set-up " << t_setup << " s\n";
    for (const std::string& n : plant.notes()) std::cout << "  note: " << n << "\n";
    {
      const dynamics::LoadModel& lm = cfg.loads;
      std::printf(
          "loads: P %.2f constant power, %.2f constant current; Q %.2f, %.2f; the rest constant "
          "impedance (%td loads kept in the reduced network, %td buses in it)\n",
          lm.p_power, lm.p_current, lm.q_power, lm.q_current,
          static_cast<std::ptrdiff_t>(plant.dae().n_loads()),
          static_cast<std::ptrdiff_t>(plant.dae().n_gen_bus()));
    }
    for (const EventArg& e : events) {
      const dynamics::Event ev = resolve(e, net);
      plant.schedule(ev);
      std::cout << "event " << e.option << " " << e.text;
      if (ev.kind != dynamics::EventKind::load_step)
        std::cout << " (branch index " << ev.index << ")";
      std::cout << "\n";
    }
    examples::TrajectoryColumns cols;
    cols.rotor_angles = true;
    for (const Bus& b : net.buses) cols.v_buses.push_back(b.number);
    examples::TrajectoryRecorder rec(plant, cols);
    const examples::RunStats run = examples::run_recorded(plant, rec, duration, false);
    std::filesystem::create_directories(out_dir);
    const std::string csv = out_dir + "/trajectory.csv";
    rec.write_csv(csv, duration, dt_out);
    std::cout << "steps " << run.steps << " (h = " << cfg.h_s << " s), Newton iterations "
              << plant.solver_stats().iterations << ", Jacobian refreshes "
              << plant.solver_stats().refreshes << ", failures " << run.failed
              << ", islanded steps " << run.islanded_steps << "\n";
    rec.print_summary();
    examples::print_collapse(plant);
    std::printf(
        "integration: wall %.4f s, CPU %.4f s for %.1f s simulated: real-time factor %.0f "
        "(wall), %.0f (CPU)\n",
        run.wall_s, run.cpu_s, plant.time_s(), plant.time_s() / run.wall_s,
        plant.time_s() / run.cpu_s);
    std::cout << "wrote " << csv << "\n";
    if (rec.plot(csv, out_dir + "/trajectory.gp", out_dir + "/trajectory.png",
                 raw_path.empty() ? std::string("NPCC 140-bus")
                                  : std::filesystem::path(raw_path).filename().string()))
      std::cout << "wrote " << out_dir << "/trajectory.png\n";
    return run.failed ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
}
