// The bias against temperature of a thermal session with a thermal model's curve: per axis the
// 10 s means of the raw output, heating and cooling in two colours, the model's bias p(T) and a
// band of twice the residual RMS the fit left (its "fit" record) about it, through gnuplot.
#pragma once

#include <string>

#include "gyrocal/models/thermal_fit.hpp"

namespace gyrocal {

// Returns "" or why no PNG was made; the .dat and .gp beside the PNG stay either way.
std::string write_thermal_plot(const ThermalSeries& series, const ThermalModel& model, const std::string& png_path);

}  // namespace gyrocal
