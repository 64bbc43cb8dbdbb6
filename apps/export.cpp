#include "gyrocal/deploy/export.hpp"

#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/sha256.hpp"

#include "common.hpp"

namespace gyrocal::cli {

void add_export(CLI::App& app) {
  struct Flags {
    std::string model, format = "c", out, prefix = "gyrocal", numeric = "f32", device;
    double lsb_per_dps = 0, range_dps = 0, max_dropped_dps = 0.1, accel_lsb_per_g = 0;
    bool allow_partial = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "export", "Write a model for firmware: a self-contained C header, or PX4 / ArduPilot gyro offsets (rad/s)");
  cmd->add_option("--model", f->model, "Model file (JSON)")->required();
  cmd->add_option("--format", f->format, "c (a C99 header), px4 (QGroundControl .params) or ardupilot (.parm)")
      ->capture_default_str();
  cmd->add_option("--out", f->out, "File to write (NAME.h for c)")->required();
  cmd->add_option("--prefix", f->prefix, "C names: PREFIX_compensate, PREFIX_self_test, ...")->capture_default_str();
  cmd->add_option("--numeric", f->numeric,
                  "f32 (float), f64 (double) or q31 (int16 counts to int32 rates in 2^-16 deg/s; needs --lsb-per-dps)")
      ->capture_default_str();
  cmd->add_option("--lsb-per-dps", f->lsb_per_dps, "The gyro's sensitivity, LSB/(deg/s): the counts of q31")
      ->check(positive_finite());
  cmd->add_option("--accel-lsb-per-g", f->accel_lsb_per_g,
                  "The accelerometer's sensitivity, LSB/g: the counts of q31 for a model with an accelerometer part")
      ->check(positive_finite());
  cmd->add_option("--range-dps", f->range_dps,
                  "Valid raw output, +- deg/s on every axis (default: the model's own range)")
      ->check(positive_finite());
  cmd->add_option("--device", f->device, "px4, ardupilot: the device named in the file's comment");
  cmd->add_option("--max-dropped-dps", f->max_dropped_dps,
                  "px4, ardupilot: the largest rate error, deg/s, that dropping all but the offsets may cause for "
                  "exit 0")
      ->check(positive_finite())
      ->capture_default_str();
  cmd->add_flag("--allow-partial", f->allow_partial,
                "px4, ardupilot: exit 0 even when the dropped part exceeds --max-dropped-dps");
  cmd->callback([f] {
    if (f->format != "c" && f->format != "px4" && f->format != "ardupilot")
      throw_usage("--format '" + f->format + "': expected c, px4 or ardupilot");
    check_paths({f->model}, {f->out});
    ExportOptions o;
    o.prefix = f->prefix;
    o.numeric = parse_numeric(f->numeric);
    o.lsb_per_dps = f->lsb_per_dps;
    o.accel_lsb_per_g = f->accel_lsb_per_g;
    o.range_dps = f->range_dps;
    if (f->format == "c") check_c_prefix(o.prefix);
    // The model is parsed from the very bytes that are hashed.
    const std::string text = read_text_file(f->model);
    o.model_name = std::filesystem::path(f->model).filename().string();
    o.model_sha256 = sha256_hex(text);
    if (f->out != "-") o.header_name = std::filesystem::path(f->out).filename().string();
    const std::unique_ptr<Model> model = model_from_json(parse_json(text, f->model), f->model);
    if (f->format == "c") {
      const CHeader h = export_c_header(*model, o);
      write_text_file(f->out, h.text);
      const std::string accuracy =
          o.numeric == Numeric::q31
              ? fmt::format("{:.3f} output LSB (2^-16 deg/s) at most, tolerance 1", h.accuracy.max_error_lsb)
              : fmt::format("{:.3g} deg/s at most, tolerance {:g} deg/s", h.accuracy.max_error_dps,
                            tolerance_dps(o.numeric));
      fmt::print(summary(), "{}: the {} model in {} C ({}_compensate{}), {} bytes of model data, {} golden vectors\n",
                 f->out, model->type(), to_string(o.numeric), o.prefix, o.numeric == Numeric::q31 ? "_q" : "",
                 h.data_bytes, h.golden_vectors);
      fmt::print(summary(), "  against the library on {} inputs over {}: {}\n", h.accuracy.inputs, h.range.source,
                 accuracy);
      return;
    }
    const FlightStack stack = f->format == "px4" ? FlightStack::px4 : FlightStack::ardupilot;
    const ParameterFile p = export_parameters(*model, stack, o, f->device);
    const bool within = p.dropped_max_dps <= f->max_dropped_dps;
    if (!within && !f->allow_partial) {
      std::string list;
      for (const std::string& line : p.dropped) list += "\n  " + line;
      throw Error(
          fmt::format("{} holds the gyro offsets only; it cannot hold:{}\nThat is more than --max-dropped-dps "
                      "{:g} deg/s: nothing written. Give --allow-partial to write the offsets anyway.",
                      f->format, list, f->max_dropped_dps));
    }
    write_text_file(f->out, p.text);
    fmt::print(summary(), "{}: {} gyro offsets (rad/s) x {:+.9g} y {:+.9g} z {:+.9g}\n", f->out, f->format,
               p.offset_rad_s[0], p.offset_rad_s[1], p.offset_rad_s[2]);
    std::string dropped = fmt::format("{} cannot hold, and this file leaves out:", f->format);
    for (const std::string& line : p.dropped) dropped += "\n  " + line;
    warn(dropped + (within ? fmt::format("\n  (within --max-dropped-dps {:g} deg/s)", f->max_dropped_dps)
                           : "\n  (written anyway: --allow-partial)"));
  });
}

}  // namespace gyrocal::cli
