#pragma once
// What closes the simulator's loop: a controller and the state it is fed. By default the
// cascaded PID (flight_controller.hpp) flies on the true state; a closed-loop run replaces
// either — the controller by any other law (LQR, sliding mode: uavkf/control/), the truth by
// an estimator run on the sensor samples as the simulator produces them (the estimator in the
// loop, with its rates and latencies: control/estimator_feedback.hpp). The simulator knows
// nothing of filters: it calls these two interfaces once per physics step.
#include <vector>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/sim/quadrotor.hpp"
#include "uavkf/sim/trajectory.hpp"

namespace uavkf::sim {

/// What a controller sees at one physics step.
struct ControlInput {
  double t_s;                   ///< the step's start
  double dt_s;                  ///< the physics step (the controller runs at the physics rate)
  const QuadrotorState& state;  ///< the state fed back: the truth or an estimate
  const Reference& reference;
  const FlightLog&
      log;  ///< every sensor sample produced so far (a controller may run its own estimators on it)
};

class Controller {
 public:
  virtual ~Controller() = default;
  /// Rotor speed commands, rad/s, for the coming physics step.
  virtual Vec4 command(const ControlInput& in) = 0;
  /// Re-allocation for rotors that lost effectiveness (fault-tolerant flight); false, and
  /// nothing changed, when the law cannot or the estimate is out of range.
  virtual bool set_rotor_effectiveness(const Vec4& /*effectiveness*/) { return false; }
};

class StateFeedback {
 public:
  virtual ~StateFeedback() = default;
  /// The state the controller acts on at t_s, from the samples in `log` (those produced up to
  /// t_s; an aiding sample counts once t_s reaches its t_received_s). `truth` is there for
  /// the truth feedback and for scoring; an estimator must not read it.
  virtual QuadrotorState state(double t_s, const QuadrotorState& truth, const FlightLog& log) = 0;
};

/// One record of the loop, at the times of the truth samples (FlightLog::truth[i] and
/// record[i] are the same instant; the last truth sample has none): what the controller was
/// asked, what it was fed and what it commanded for the physics step that starts there.
struct ControlSample {
  double t_s;
  Reference reference;
  Vec3 fed_p_n, fed_v_n;
  Eigen::Quaterniond fed_q_nb;
  Vec4 command_radps;
};

/// The parts of the loop a run replaces; null: the default (the cascaded PID on
/// SimulationConfig::gains; the truth). The objects outlive the run and are used from it alone.
struct ClosedLoop {
  Controller* controller = nullptr;
  StateFeedback* feedback = nullptr;
  std::vector<ControlSample>* record = nullptr;  ///< filled at the truth samples' times when given
};

}  // namespace uavkf::sim
