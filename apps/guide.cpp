// gyrocal guide: a calibration session walked through live on the terminal while it is recorded,
// then fitted (docs/recording.md).
#include "gyrocal/guide/guide.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/text.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

using Clock = std::chrono::steady_clock;

// The terminal in single-key mode while the session runs (q ends it), restored at the end.
class Keys {
 public:
  explicit Keys(bool on) {
    if (!on || ::tcgetattr(0, &saved_) != 0) return;
    termios t = saved_;
    t.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    active_ = ::tcsetattr(0, TCSANOW, &t) == 0;
  }
  ~Keys() {
    if (active_) ::tcsetattr(0, TCSANOW, &saved_);
  }
  Keys(const Keys&) = delete;
  Keys& operator=(const Keys&) = delete;
  // The key pressed since the last call, or 0.
  char key() const {
    if (!active_) return 0;
    pollfd p{0, POLLIN, 0};
    char c = 0;
    if (::poll(&p, 1, 0) > 0 && ::read(0, &c, 1) == 1) return c;
    return 0;
  }

 private:
  termios saved_{};
  bool active_ = false;
};

std::string bar(double fraction, int width) {
  const int full = static_cast<int>(std::lround(std::clamp(fraction, 0.0, 1.0) * width));
  return "[" + std::string(static_cast<std::size_t>(full), '#') +
         std::string(static_cast<std::size_t>(width - full), '-') + "]";
}

// The session on the terminal: a screen redrawn at most ten times a second, or, without a
// terminal, plain lines (each message, each new instruction).
class GuideScreen : public RecordObserver {
 public:
  // q_completes: q ends the session as its user's end (a thermal session), not as an interruption.
  GuideScreen(GuideSession& session, std::string out, bool terminal, bool q_completes)
      : s_(session),
        out_(std::move(out)),
        terminal_(terminal),
        q_completes_(q_completes),
        keys_(terminal && ::isatty(0) == 1) {}

  void start(const std::vector<std::string>& declarations) override {
    s_.declare(declarations);
    line(fmt::format("recording into {}; the gyro's full scale {:g} deg/s", printable(out_), s_.full_scale_dps()));
  }
  void sample(double t_s, const LiveSample& sample) override {
    s_.add(t_s, sample);
    for (GuideMessage& m : s_.take_messages()) {
      history_.push_back(m);
      line(fmt::format("[{:8.1f} s] {}{}", m.t_s, m.warning ? "warning: " : "", m.text));
    }
    if (!terminal_ && s_.view().instruction != shown_) {
      shown_ = s_.view().instruction;
      line(fmt::format("[{:8.1f} s] {}", t_s, shown_));
    }
    draw(false);
  }
  void idle() override {
    if (keys_.key() == 'q') quit_ = true;
    draw(false);
  }
  std::string stop() const override {
    if (quit_) return "q pressed";
    if (!s_.refusal().empty()) return "the guide's refusal: " + s_.refusal();
    return s_.finished() ? "the guide's last step" : "";
  }
  bool complete() const override { return (!quit_ || q_completes_) && s_.refusal().empty(); }
  void draw(bool force) {
    if (!terminal_) return;
    const Clock::time_point now = Clock::now();
    if (!force && now - drawn_ < std::chrono::milliseconds(100)) return;
    drawn_ = now;
    const GuideView& v = s_.view();
    std::string text = "\x1b[H\x1b[J";
    text += fmt::format("gyrocal guide: {}            t {:.1f} s\n", v.title, v.t_s);
    text += fmt::format("{}\n\n", v.tally);
    text += fmt::format("  {}\n", v.instruction);
    if (!v.progress_text.empty()) text += fmt::format("  {} {}\n", bar(v.progress, 40), v.progress_text);
    text += fmt::format("\n  {}   gyro {:8.2f} {:8.2f} {:8.2f} deg/s", v.still ? "still " : "moving", v.gyro_dps[0],
                        v.gyro_dps[1], v.gyro_dps[2]);
    if (v.has_accel)
      text += fmt::format("   accel {:6.2f} {:6.2f} {:6.2f} m/s^2", v.accel_mps2[0], v.accel_mps2[1], v.accel_mps2[2]);
    if (v.has_temp) text += fmt::format("   {:.2f} C", v.temp_c);
    text += "\n\n";
    const std::size_t from = history_.size() > 8 ? history_.size() - 8 : 0;
    for (std::size_t k = from; k < history_.size(); ++k)
      text +=
          fmt::format("  {:7.1f} s  {}{}\n", history_[k].t_s, history_[k].warning ? "WARNING: " : "", history_[k].text);
    text += "\n  q: end the session (the log is kept)\n";
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
  }

 private:
  GuideSession& s_;
  std::string out_;
  bool terminal_, q_completes_;
  Keys keys_;
  bool quit_ = false;
  std::string shown_;
  std::vector<GuideMessage> history_;
  Clock::time_point drawn_{};

  void line(const std::string& text) {
    if (terminal_) return;
    fmt::print(stdout, "{}\n", text);
    std::fflush(stdout);
  }
};

// A verb of this program run in this process on its own arguments, as from the command line.
void run_verb(const std::vector<std::string>& args) {
  CLI::App app;
  add_fit(app);
  add_allan(app);
  fmt::print(summary(), "\n$ gyrocal");
  for (const std::string& a : args) fmt::print(summary(), " {}", a);
  fmt::print(summary(), "\n");
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  app.parse(reversed);
}

// session.csv -> session-model.json
std::string beside(const std::string& log, const std::string& suffix) {
  std::filesystem::path p(log);
  return (p.parent_path() / (p.stem().string() + suffix)).string();
}

struct Flags {
  DeviceFlags device;
  std::string out, procedure, plan, model_out;
  bool static_log = false, thermal = false, plain = false;
  ProcedureOptions procedure_options;
  GuideOptions guide;
  StaticFlags detect;
};

void fit_session(const Flags& f, const GuideSession& session, const std::string& model_out) {
  if (f.static_log) {
    run_verb({"allan", "--log", f.out, "--json", beside(f.out, "-allan.json")});
    return;
  }
  if (f.thermal) {
    run_verb({"fit", "--thermal", "--log", f.out, "--out", model_out});
    return;
  }
  std::vector<std::string> args{"fit",
                                "--procedure",
                                to_string(f.guide.procedure.kind),
                                "--log",
                                f.out,
                                "--out",
                                model_out,
                                "--full-scale-dps",
                                fmt::format("{:g}", session.full_scale_dps())};
  // The detector's settings, the guide's: what it accepted, the fit finds.
  const StaticOptions& d = f.guide.detect;
  args.insert(args.end(), {"--static-window-s", fmt::format("{:g}", d.window_s), "--static-threshold",
                           fmt::format("{:g}", d.threshold), "--static-max-rate-dps",
                           fmt::format("{:g}", d.max_rate_dps), "--min-static-s", fmt::format("{:g}", d.min_static_s),
                           "--static-edge-s", fmt::format("{:g}", d.edge_s)});
  if (f.guide.procedure.kind == ProcedureKind::ferraris)
    args.insert(args.end(), {"--turn-deg", fmt::format("{:g}", f.guide.procedure.turn_deg)});
  if (session.redone()) {
    // Steps were asked again: the log holds rests and motions that are not the procedure's, so the
    // fit takes the ones the guide accepted.
    const std::string parts_path = beside(f.out, "-parts.json");
    Json parts = Json::object();
    for (const auto& [name, rows] : session.parts()) parts[name] = {rows.first, rows.second};
    AtomicFile file(parts_path);
    file.write(parts.dump(2) + "\n");
    file.commit_alone();
    info(fmt::format("{}: the rests and turns the guide accepted (steps were asked again)", parts_path));
    args.insert(args.end(), {"--parts", parts_path});
  }
  run_verb(args);
}

}  // namespace

void add_guide(CLI::App& app) {
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "guide",
      "Walk through a calibration session live while it is recorded from a sensor (as gyrocal record): the pose to "
      "hold and a bar that fills while it is still, when and where to move, warnings of a rest too short or a "
      "saturated motion with the step asked again; then fit it (fit --procedure, allan or fit --thermal)");
  add_device_flags(cmd, f->device);
  cmd->add_option("--out", f->out, "The session's log to write (never an existing file)")->required();
  cmd->add_option("--model-out", f->model_out, "The model the fit writes (default: the log's name with -model.json)");
  cmd->add_option("--procedure", f->procedure, "ferraris or multi-position: the hand-held procedure to walk through");
  cmd->add_option("--plan", f->plan, "Or a procedure file (plan --procedure) to walk through");
  cmd->add_flag("--static", f->static_log, "A static session for allan, --minutes long");
  cmd->add_flag("--thermal", f->thermal,
                "A thermal session for fit --thermal: the temperature shown; --minutes or q ends it");
  cmd->add_option("--minutes", f->guide.minutes, "--static, --thermal: the session's length (min)")
      ->check(positive_finite());
  cmd->add_option("--poses", f->procedure_options.poses, "multi-position: the poses after the initial rest")
      ->capture_default_str();
  cmd->add_option("--hold-s", f->procedure_options.hold_s,
                  "Each pose's hold (s; default 5 ferraris, 3 multi-position); the detector must find it still for "
                  "this less its window and edges");
  cmd->add_option("--initial-rest-s", f->procedure_options.initial_rest_s, "multi-position: the first rest (s)")
      ->capture_default_str();
  cmd->add_option("--turn-deg", f->procedure_options.turn_deg, "ferraris: each turn's angle (deg)")
      ->capture_default_str();
  cmd->add_option("--range-dps", f->guide.full_scale_dps,
                  "The gyro's full scale (deg/s); default the stream's fs_dps, else 250")
      ->check(positive_finite());
  cmd->add_flag("--plain", f->plain, "Plain progress lines even on a terminal");
  add_static_flags(cmd, f->detect, false);
  cmd->callback([f] {
    const int modes =
        (f->procedure.empty() ? 0 : 1) + (f->plan.empty() ? 0 : 1) + (f->static_log ? 1 : 0) + (f->thermal ? 1 : 0);
    if (modes != 1) throw_usage("guide: give one of --procedure, --plan, --static or --thermal");
    if (f->static_log && !(f->guide.minutes > 0)) throw_usage("guide --static: give --minutes, the log's length");
    const std::string& source = f->device.prepare("guide");
    const std::string model_out = f->model_out.empty() ? beside(f->out, "-model.json") : f->model_out;
    check_paths({source, f->plan}, {f->out, model_out});
    GuideOptions& g = f->guide;
    g.detect = f->detect.options;
    g.mode = f->static_log ? GuideMode::static_log : f->thermal ? GuideMode::thermal : GuideMode::procedure;
    if (!f->procedure.empty()) {
      f->procedure_options.kind = parse_procedure(f->procedure);
      f->procedure_options.validate();
      g.procedure = make_procedure(f->procedure_options);
    } else if (!f->plan.empty()) {
      g.procedure = read_procedure(f->plan);
    }
    GuideSession session(g);
    const bool terminal = !f->plain && ::isatty(1) == 1;
    GuideScreen screen(session, f->out, terminal, f->thermal);
    f->device.o.observer = &screen;
    if (g.mode == GuideMode::procedure) info(procedure_instructions(g.procedure));
    const RecordSummary s = f->device.record(f->out);
    screen.draw(true);
    print_record_summary(f->out, s);
    if (!session.refusal().empty())
      throw Error(
          fmt::format("{}: {}; the {} samples received are kept", printable(f->out), session.refusal(), s.samples));
    if (!session.finished() && (s.partial || !f->thermal)) {
      warn(
          fmt::format("{}: the session ended ({}) before its last step; the log is kept: fit it by hand once it "
                      "holds the steps",
                      printable(f->out), s.end));
      return;
    }
    fit_session(*f, session, model_out);
  });
}

}  // namespace gyrocal::cli
