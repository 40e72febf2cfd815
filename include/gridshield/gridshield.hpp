// SPDX-License-Identifier: MIT
// Everything in gridshield that needs only Eigen and nlohmann/json, in one include.
//
// Contains every public header under include/gridshield/: core, concepts, shield, control,
// power (network, power flow, PTDF, contingencies, dynamics, the embedded NPCC 140-bus case and
// Npcc140Plant), verify (CVU, swing twin), dt (inference, DtPolicy, training), io/safetensors,
// io/model_search, data (behaviour policy, reward, dataset generator), telemetry, eval, npcc.
//
// Leaves out:
//  * io/hdf5_dataset.hpp and io/hdf5_dataset_writer.hpp, which need HDF5: include them
//    yourself and link gridshield::hdf5, the optional component that exists where gridshield is
//    part of your build (add_subdirectory, FetchContent) and HDF5 was found;
//  * the detail/ headers (dt/detail, power/detail, telemetry/detail), implementation details
//    that the headers above include where they need them.
//
// core/no_alloc.hpp is included, but it only declares the allocation counter and NoAllocGuard:
// global operator new/malloc are replaced only where a program expands
// GRIDSHIELD_DEFINE_COUNTING_NEW itself.
//
// Each header also compiles on its own; include only the ones you use to save compile time
// (gridshield/shield.hpp is the shield module alone).
#pragma once

// core and concepts
#include "gridshield/concepts/plant.hpp"
#include "gridshield/concepts/policy.hpp"
#include "gridshield/concepts/verifier.hpp"
#include "gridshield/core/clock.hpp"
#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/no_alloc.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

// shield
#include "gridshield/shield.hpp"
#include "gridshield/shield/audit_log.hpp"
#include "gridshield/shield/decision_record.hpp"
#include "gridshield/shield/shielded_controller.hpp"

// control
#include "gridshield/control/box_qp.hpp"
#include "gridshield/control/care.hpp"
#include "gridshield/control/lqr.hpp"
#include "gridshield/control/lqr_ace.hpp"
#include "gridshield/control/lyapunov.hpp"
#include "gridshield/control/nelder_mead.hpp"
#include "gridshield/control/pid_agc.hpp"

// power: network, power flow, sensitivities, dynamics, the NPCC 140-bus case and plant
#include "gridshield/npcc/case.hpp"
#include "gridshield/npcc/data/npcc140_dyr.hpp"
#include "gridshield/npcc/data/npcc140_raw.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/rules.hpp"
#include "gridshield/power/contingency.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/events.hpp"
#include "gridshield/power/dynamics/gencls.hpp"
#include "gridshield/power/dynamics/genrou.hpp"
#include "gridshield/power/dynamics/grid_data.hpp"
#include "gridshield/power/dynamics/ieeex1.hpp"
#include "gridshield/power/dynamics/tgov1.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"
#include "gridshield/power/io/psse_dyr.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/islands.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/observation_layout.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ptdf.hpp"
#include "gridshield/power/small_signal.hpp"
#include "gridshield/power/ybus.hpp"

// verify
#include "gridshield/verify/counterfactual_twin.hpp"
#include "gridshield/verify/cvu.hpp"
#include "gridshield/verify/swing_twin.hpp"

// dt: Decision Transformer inference, policy and training; safetensors
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/ops/attention.hpp"
#include "gridshield/dt/ops/gelu.hpp"
#include "gridshield/dt/ops/layernorm.hpp"
#include "gridshield/dt/parallel.hpp"
#include "gridshield/dt/policy.hpp"
#include "gridshield/dt/probe.hpp"
#include "gridshield/dt/train/adamw.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/fit.hpp"
#include "gridshield/dt/train/model.hpp"
#include "gridshield/dt/train/ops/attention.hpp"
#include "gridshield/dt/train/ops/dropout.hpp"
#include "gridshield/dt/train/ops/embedding.hpp"
#include "gridshield/dt/train/ops/gelu.hpp"
#include "gridshield/dt/train/ops/layernorm.hpp"
#include "gridshield/dt/train/ops/linear.hpp"
#include "gridshield/dt/train/ops/loss.hpp"
#include "gridshield/dt/train/ops/tanh_head.hpp"
#include "gridshield/dt/train/params.hpp"
#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/dt/workspace.hpp"
#include "gridshield/io/model_search.hpp"
#include "gridshield/io/safetensors.hpp"

// data: behaviour policy, reward, dataset generator (its HDF5 writer is io/hdf5_*, left out)
#include "gridshield/data/behaviour.hpp"
#include "gridshield/data/generator.hpp"
#include "gridshield/data/reward.hpp"

// telemetry
#include "gridshield/telemetry/faults.hpp"
#include "gridshield/telemetry/faulty_plant.hpp"
#include "gridshield/telemetry/holding_fallback.hpp"
#include "gridshield/telemetry/observation_guard.hpp"

// eval
#include "gridshield/eval/cost_curves.hpp"
#include "gridshield/eval/host.hpp"
#include "gridshield/eval/matrix_pencil.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/eval/statistics.hpp"

// npcc: the default NPCC shield and its helpers
#include "gridshield/npcc/area_signals.hpp"
#include "gridshield/npcc/certify_fallback.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/lqr_ace_loop.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"
#include "gridshield/npcc/tune_agc.hpp"
#include "gridshield/npcc/tuned_agc.hpp"
