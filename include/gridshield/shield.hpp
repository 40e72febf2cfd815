// SPDX-License-Identifier: MIT
// The shield module in one include: the concepts, ShieldedController, DecisionRecord, AuditLog.
#pragma once

#include "gridshield/concepts/plant.hpp"
#include "gridshield/concepts/policy.hpp"
#include "gridshield/concepts/verifier.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/shield/audit_log.hpp"
#include "gridshield/shield/decision_record.hpp"
#include "gridshield/shield/shielded_controller.hpp"
