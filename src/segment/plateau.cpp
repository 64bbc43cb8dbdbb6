#include "gyrocal/segment/plateau.hpp"

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/csv_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/number_text.hpp"

namespace gyrocal {

void write_means(const std::string& path, const PlateauTable& table, const std::string& comment) {
  std::string out;
  append_comment(out, comment);
  // The time columns are written when every plateau has them (tables built from a log do).
  bool times = true;
  for (const Plateau& p : table.rows) times = times && std::isfinite(p.t_start_s) && std::isfinite(p.t_end_s);
  out += times ? "axis,rate_dps,n,gx,gy,gz,sd_gx,sd_gy,sd_gz,wx,wy,wz,t_start_s,t_end_s\n"
               : "axis,rate_dps,n,gx,gy,gz,sd_gx,sd_gy,sd_gz,wx,wy,wz\n";
  for (const Plateau& p : table.rows) {
    out.push_back(axis_letter(p.axis));
    out.push_back(',');
    append_number(out, p.rate_dps);
    out.push_back(',');
    out += std::to_string(p.n);
    for (const Eigen::Vector3d* v : {&p.raw_dps, &p.raw_sd_dps, &p.true_dps})
      for (int i = 0; i < 3; ++i) {
        out.push_back(',');
        append_number(out, (*v)[i]);
      }
    if (times) {
      out.push_back(',');
      append_number(out, p.t_start_s);
      out.push_back(',');
      append_number(out, p.t_end_s);
    }
    out.push_back('\n');
  }
  write_text_file(path, out);
}

PlateauTable parse_means(const std::string& text, const std::string& source) {
  static const char* const kColumns = "axis,rate_dps,n,gx,gy,gz,sd_gx,sd_gy,sd_gz,wx,wy,wz";
  const CsvTable csv = parse_csv_table(text, source);
  if (csv.names.empty()) throw_at(source, 0, std::string("no header row: expected ") + kColumns);
  const std::string has = std::string(": a plateau-means file has ") + kColumns;
  const std::size_t axis = csv.column("axis", has), rate = csv.column("rate_dps", has), n = csv.column("n", has);
  std::array<std::size_t, 3> g{}, sd{}, w{};
  // In the order of the file's definition, so that the first missing column is the one named.
  for (int i = 0; i < 3; ++i) g[static_cast<std::size_t>(i)] = csv.column(std::string("g") + axis_letter(i), has);
  for (int i = 0; i < 3; ++i) sd[static_cast<std::size_t>(i)] = csv.column(std::string("sd_g") + axis_letter(i), has);
  for (int i = 0; i < 3; ++i) w[static_cast<std::size_t>(i)] = csv.column(std::string("w") + axis_letter(i), has);
  const std::optional<std::size_t> t_start = csv.find("t_start_s"), t_end = csv.find("t_end_s");
  PlateauTable table;
  table.source = source;
  for (const CsvTable::Row& row : csv.rows) {
    Plateau p;
    const std::string& name = row.fields[axis];
    if (name != "x" && name != "y" && name != "z")
      throw_at(source, row.line, "column 'axis': expected x, y or z, found '" + name + "'");
    p.axis = name[0] - 'x';
    p.rate_dps = csv.number(row, rate);
    const double count = csv.number(row, n);
    if (count < 1 || count != std::floor(count) || count > 9007199254740992.0)
      throw_at(source, row.line, "column 'n': expected a whole sample count from 1 to 2^53");
    p.n = static_cast<std::size_t>(count);
    for (std::size_t i = 0; i < 3; ++i) {
      p.raw_dps[static_cast<Eigen::Index>(i)] = csv.number(row, g[i]);
      p.raw_sd_dps[static_cast<Eigen::Index>(i)] = csv.number(row, sd[i]);
      if (p.raw_sd_dps[static_cast<Eigen::Index>(i)] < 0)
        throw_at(source, row.line,
                 "column 'sd_g" + std::string(1, axis_letter(static_cast<int>(i))) +
                     "': expected a standard deviation >= 0 deg/s");
      p.true_dps[static_cast<Eigen::Index>(i)] = csv.number(row, w[i]);
    }
    if (t_start) p.t_start_s = csv.number(row, *t_start);
    if (t_end) p.t_end_s = csv.number(row, *t_end);
    table.rows.push_back(p);
  }
  if (table.rows.empty()) throw_at(source, 0, "no plateau rows after the header");
  return table;
}

PlateauTable read_means(const std::string& path) { return parse_means(read_text_file(path), path); }

}  // namespace gyrocal
