// gyrocal guide: a calibration session walked through live, sample by sample, as gyrocal record
// receives them (docs/recording.md).
//
// GuideSession takes each sample and says what the person holding the sensor must do now: the
// pose to hold and how long it has been still, the turn and how far it has gone, where to move
// next. What is still is decided by the fit's own static detector (segment/static_detect.hpp),
// run on the whole session so far every detect_every_s of the samples' time, so that a rest the
// guide accepts is one the fit finds. A rest counts when the detector has found it still for the
// step's hold less the detector's window and edges (needed_s()). The session asks a step again,
// with a warning, when:
//   - a rest ends before it counted (too short);
//   - a motion into it reached the gyro's full scale (saturated: the fit would leave it out), said
//     at the first saturated sample and again, with the step, at the next rest;
//   - Ferraris: the pose is another face than the step's, or a turn's angle is off the
//     procedure's by more than 20 % (the fit's own warning limit).
// The static and thermal sessions (for allan and fit --thermal) have no steps: a length, the
// temperature and a warning when the sensor moves (a 1 s block's gyro variance or mean off the
// first blocks' by the detector's threshold and max_rate_dps).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/acquire/lines.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/segment/static_detect.hpp"

namespace gyrocal {

enum class GuideMode { procedure, static_log, thermal };

struct GuideOptions {
  GuideMode mode = GuideMode::procedure;
  Procedure procedure;               // GuideMode::procedure: the steps (make_procedure or a plan file)
  double minutes = 0;                // static and thermal: the session's length, min (0: until ended)
  double full_scale_dps = 0;         // the gyro's full scale; 0: the stream's fs_dps, else 250
  double saturated_fraction = 0.99;  // a sample at this share of the full scale is saturated
  double turn_tolerance = 0.2;       // Ferraris: a turn off the procedure's angle by more is done again
  StaticOptions detect;              // the fit's detector and its settings (fit --procedure takes the same)
  double detect_every_s = 0.25;      // the detector runs again after this much of the samples' time
  void validate() const;
};

struct GuideMessage {
  double t_s = 0;
  bool warning = false;
  std::string text;
};

// What the screen shows now.
struct GuideView {
  std::string title;        // "step 4 of 17"
  std::string instruction;  // "HOLD STILL: +x up (x_p)"
  double progress = 0;      // 0 to 1: of the still time needed, of the turn, of the session's length
  std::string progress_text;
  bool still = false;  // the detector's verdict on the latest samples
  std::string tally;   // "rests 3 of 9, turns 1 of 3"
  double t_s = 0;
  Eigen::Vector3d gyro_dps = Eigen::Vector3d::Zero(), accel_mps2 = Eigen::Vector3d::Zero();
  double temp_c = 0;
  bool has_accel = false, has_temp = false;
};

class GuideSession {
 public:
  explicit GuideSession(GuideOptions options);

  // The stream's declarations (fs_dps=... from its header), before the first sample.
  void declare(const std::vector<std::string>& declarations);
  // Each sample as it is written to the log (t_s: the log's t).
  void add(double t_s, const LiveSample& sample);
  // The last step done (or the length reached): the session may end.
  bool finished() const { return finished_; }
  // Non-empty: the stream cannot make this session (no accelerometer, no temperature).
  const std::string& refusal() const { return refusal_; }
  const GuideView& view() const { return view_; }
  // The messages since the last call: steps done, what to do next, warnings.
  std::vector<GuideMessage> take_messages();
  // A step was asked again: the session holds rests and motions that are not the procedure's.
  bool redone() const { return redone_; }
  // The accepted rests (and Ferraris' turns) as the fit's hand annotation (fit --parts), in the
  // log's data rows.
  Parts parts() const;
  double full_scale_dps() const { return full_scale_dps_; }
  double needed_s(std::size_t step) const;  // the still time rest step `step` needs, s
  const RateLog& log() const { return log_; }

 private:
  struct Accepted {
    std::size_t step = 0;
    StaticInterval interval;
  };
  GuideOptions o_;
  RateLog log_;
  GuideView view_;
  std::vector<GuideMessage> messages_;
  std::string refusal_;
  std::vector<Accepted> accepted_;
  std::size_t next_ = 0;      // the next rest step to accept
  std::size_t judged_ = 0;    // intervals starting before this row are judged
  double next_detect_s_ = 0;  // the samples' time of the next detection
  double full_scale_dps_ = 250;
  bool declared_scale_ = false, finished_ = false, redone_ = false, moving_ = false, saturated_now_ = false;
  std::optional<StaticInterval> current_;  // the rest going on, if the latest samples are still
  // static and thermal sessions: the motion check by 1 s blocks
  struct Block {
    std::size_t n = 0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum_sq = Eigen::Vector3d::Zero();
  };
  Block block_;
  std::vector<double> rest_var_;  // the first blocks' gyro variances, summed over the axes
  std::optional<Eigen::Vector3d> last_mean_dps_;
  double block_start_s_ = 0, temp_min_c_ = 0, temp_max_c_ = 0;
  std::vector<std::pair<double, double>> temp_history_;  // (t, temp) a sample a second

  void say(double t, bool warning, std::string text);
  void detect();
  void judge(const StaticInterval& interval, bool ongoing);
  bool accept_rest(const StaticInterval& interval);
  std::optional<double> saturated_between(std::size_t first, std::size_t last) const;
  double turn_angle_deg(std::size_t axis, const StaticInterval& before, std::size_t last_row) const;
  void advance_to_rest();
  void update_view_procedure();
  void add_untimed(double t_s, const LiveSample& s);
  std::string what_next() const;
};

}  // namespace gyrocal
