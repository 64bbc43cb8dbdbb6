// The yield report of a production line (gyrocal batch report): one HTML page from the results
// database, on the report stage's page and plots (report/html.hpp, report/svg.hpp).
//
// It shows, for the runs of one spec (the newest one used, unless one is named):
// - the totals: units, runs, first-pass yield (runs that passed) and final yield (units whose
//   newest run passed), and the yield over time (by hour of the runs' end);
// - per limit, a histogram of the units' newest values with the limit's bounds;
// - per limit, a control chart in run order: the values, their mean and the 3-sigma lines of an
//   individuals chart (sigma from the mean moving range / 1.128, NIST/SEMATECH e-Handbook of
//   Statistical Methods, 6.3.2.2), and how many points fall outside them;
// - the failing units and their reasons;
// - the passing units near a limit: within near_sigma standard errors of a bound, or, for a
//   figure without a standard error, within near_fraction of the bound's magnitude.
#pragma once

#include <string>

#include "gyrocal/batch/results_db.hpp"

namespace gyrocal {

struct YieldReportOptions {
  std::string spec_sha256;  // empty: the spec of the newest run; "all": every spec
  double near_sigma = 3;
  double near_fraction = 0.1;
  std::size_t max_listed = 500;  // rows of the failing and near-limit tables at most
};

struct YieldReport {
  std::string html;
  std::size_t units = 0, runs = 0, passed_runs = 0, passing_units = 0, failing_units = 0, near_units = 0;
};

// generated: the page's one line that may differ between runs (the time).
YieldReport yield_report(SqlConnection& db, const YieldReportOptions& options, const std::string& generated);

}  // namespace gyrocal
