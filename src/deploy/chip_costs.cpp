// The chip costs that every C header states: data/firmware_costs.csv, compiled in, read once.
#include <cmath>
#include <map>
#include <utility>

#include "gyrocal/core/builtin_data.hpp"
#include "gyrocal/core/csv_table.hpp"
#include "gyrocal/core/error.hpp"

#include "export_internal.hpp"

namespace gyrocal {

namespace {

using CostKey = std::pair<std::string, Numeric>;

std::map<CostKey, std::vector<ChipCost>> read_costs() {
  const std::string source = "data/firmware_costs.csv (built in)";
  const CsvTable t = parse_csv_table(builtin_data("firmware_costs.csv"), source);
  const std::size_t model = t.column("model"), chip = t.column("chip"), numeric = t.column("numeric");
  const std::size_t columns[] = {t.column("code_bytes"), t.column("data_bytes"), t.column("stack_bytes"),
                                 t.column("instructions_per_sample")};
  std::map<CostKey, std::vector<ChipCost>> costs;
  for (const CsvTable::Row& row : t.rows) {
    int v[4];
    for (int k = 0; k < 4; ++k) {
      const double x = t.number(row, columns[k]);
      if (!(x >= 0 && x < 1e9 && x == std::floor(x)))
        throw_at(source, row.line, "'" + t.names[columns[k]] + "' must be a whole number of at least 0");
      v[k] = static_cast<int>(x);
    }
    costs[{row.fields[model], parse_numeric(row.fields[numeric])}].push_back(
        {row.fields[chip], v[0], v[1], v[2], v[3]});
  }
  return costs;
}

}  // namespace

std::vector<ChipCost> chip_costs(const std::string& model_type, Numeric numeric) {
  static const std::map<CostKey, std::vector<ChipCost>> costs = read_costs();
  const auto it = costs.find({model_type, numeric});
  return it == costs.end() ? std::vector<ChipCost>{} : it->second;
}

}  // namespace gyrocal
