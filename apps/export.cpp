#include "gyrocal/deploy/export.hpp"

#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/sha256.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

enum class ExportFormat { c, px4, ardupilot };
constexpr EnumTable<ExportFormat, 3> kExportFormats{
    "--format", {{{ExportFormat::c, "c"}, {ExportFormat::px4, "px4"}, {ExportFormat::ardupilot, "ardupilot"}}}};

}  // namespace

void add_export(CLI::App& app) {
  struct Flags {
    std::string model, format = "c", out, numeric{to_string(ExportOptions{}.numeric)}, device;
    ExportOptions options;  // --prefix, --lsb-per-dps, --accel-lsb-per-g and --range-dps, with their defaults
    double max_dropped_dps = 0;
    double max_dropped_percent = kDefaultMaxDroppedPercent;
    bool allow_partial = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "export",
      "Write a model for firmware: a self-contained C header, or PX4 / ArduPilot parameters (gyro offsets in rad/s; "
      "a hand-held model's accelerometer offsets in m/s^2 and scales)");
  cmd->add_option("--model", f->model, "Model file (JSON)")->required();
  cmd->add_option("--format", f->format, "c (a C99 header), px4 (QGroundControl .params) or ardupilot (.parm)")
      ->capture_default_str();
  cmd->add_option("--out", f->out, "File to write (NAME.h for c)")->required();
  cmd->add_option("--prefix", f->options.prefix, "C names: PREFIX_compensate, PREFIX_self_test, ...")
      ->capture_default_str();
  cmd->add_option("--numeric", f->numeric,
                  "f32 (float), f64 (double) or q31 (int16 counts to int32 rates in 2^-16 deg/s; needs --lsb-per-dps)")
      ->capture_default_str();
  cmd->add_option("--lsb-per-dps", f->options.lsb_per_dps, "The gyro's sensitivity, LSB/(deg/s): the counts of q31")
      ->check(positive_finite());
  cmd->add_option("--accel-lsb-per-g", f->options.accel_lsb_per_g,
                  "The accelerometer's sensitivity, LSB/g: the counts of q31 for a model with an accelerometer part")
      ->check(positive_finite());
  cmd->add_option("--range-dps", f->options.range_dps,
                  "Valid raw output, +- deg/s on every axis (default: the model's own range)")
      ->check(positive_finite());
  cmd->add_option("--device", f->device, "px4, ardupilot: the device named in the file's comment");
  cmd->add_option("--device-id", f->options.device_id,
                  "px4, a thermal model: the gyro's device id (its CAL_GYRO0_ID), written as TC_G0_ID");
  cmd->add_option("--max-dropped-percent", f->max_dropped_percent,
                  "px4, ardupilot: the largest rate error that what the stack cannot hold (scale, misalignment, "
                  "nonlinearity) may leave, in % of the rate, for exit 0; the same for the accelerometer's forces")
      ->check(positive_finite())
      ->capture_default_str();
  cmd->add_option("--max-dropped-dps", f->max_dropped_dps,
                  "px4, ardupilot: also the largest rate error, deg/s, over the range (--range-dps, the model's own, "
                  "or the full scale of --lsb-per-dps); not checked unless given")
      ->check(positive_finite());
  cmd->add_flag("--allow-partial", f->allow_partial,
                "px4, ardupilot: exit 0 even when the dropped part exceeds --max-dropped-percent or --max-dropped-dps");
  cmd->callback([f] {
    const ExportFormat format = kExportFormats.parse(f->format);
    check_paths({f->model}, {f->out});
    ExportOptions o = f->options;
    o.numeric = parse_numeric(f->numeric);
    if (format == ExportFormat::c) check_c_prefix(o.prefix);
    // The model is parsed from the very bytes that are hashed.
    const std::string text = read_text_file(f->model);
    o.model_name = std::filesystem::path(f->model).filename().string();
    o.model_sha256 = sha256_hex(text);
    if (f->out != "-") o.header_name = std::filesystem::path(f->out).filename().string();
    const std::unique_ptr<Model> model = model_from_json(parse_json(text, f->model), f->model);
    if (format == ExportFormat::c) {
      const CHeader h = export_c_header(*model, o);
      write_text_file(f->out, h.text);
      const std::string accuracy =
          o.numeric == Numeric::q31
              ? fmt::format("{:.3f} output LSB (2^-16 deg/s) at most, tolerance 1", h.accuracy.max_error_lsb)
              : fmt::format("{:.3g} deg/s at most, tolerance {} ({:.0f} % of it used)", h.accuracy.max_error_dps,
                            tolerance_text(o.numeric), 100 * h.accuracy.tolerance_used);
      fmt::print(summary(), "{}: the {} model in {} C ({}_compensate{}), {} bytes of model data, {} golden vectors\n",
                 f->out, model->type(), to_string(o.numeric), o.prefix, o.numeric == Numeric::q31 ? "_q" : "",
                 h.data_bytes, h.golden_vectors);
      fmt::print(summary(), "  against the library on {} inputs over {}: {}\n", h.accuracy.inputs, h.range.source,
                 accuracy);
      if (h.thermal_vectors > 0)
        fmt::print(
            summary(),
            "  the thermal part ({}_compensate_t{}): {} more golden vectors across the range, {:.3g} {} at most\n",
            o.prefix, o.numeric == Numeric::q31 ? "_q" : "", h.thermal_vectors, h.thermal_max_error,
            o.numeric == Numeric::q31 ? "output LSB" : "deg/s");
      return;
    }
    const FlightStack stack = format == ExportFormat::px4 ? FlightStack::px4 : FlightStack::ardupilot;
    const ParameterFile p = export_parameters(*model, stack, o, f->device);
    const std::string note = check_dropped(p, stack, f->max_dropped_percent, f->max_dropped_dps, f->allow_partial);
    write_text_file(f->out, p.text);
    std::string values;
    for (const StackParameter& q : p.parameters) values += fmt::format(" {} {}", q.name, q.text);
    fmt::print(summary(), "{}: {} parameters:{}\n", f->out, f->format, values);
    warn(note);
  });
}

}  // namespace gyrocal::cli
