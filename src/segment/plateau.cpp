#include "gyrocal/segment/plateau.hpp"

#include <charconv>
#include <sstream>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"

namespace gyrocal {

void write_means(const std::string& path, const PlateauTable& table, const std::string& comment) {
  std::string out;
  if (!comment.empty()) {
    std::stringstream ss(comment);
    std::string line;
    while (std::getline(ss, line)) out += "# " + line + "\n";
  }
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
  static const std::vector<std::string> required = {"axis",  "rate_dps", "n",     "gx", "gy", "gz",
                                                    "sd_gx", "sd_gy",    "sd_gz", "wx", "wy", "wz"};
  PlateauTable table;
  table.source = source;
  std::stringstream ss(text);
  std::string line;
  std::size_t line_no = 0;
  std::vector<std::string> header;
  std::vector<int> index;  // position of each required column, then t_start_s, t_end_s
  auto split = [](const std::string& l) {
    std::vector<std::string> fields;
    std::stringstream ls(l);
    std::string f;
    while (std::getline(ls, f, ',')) {
      const auto b = f.find_first_not_of(" \t\r"), e = f.find_last_not_of(" \t\r");
      fields.push_back(b == std::string::npos ? std::string() : f.substr(b, e - b + 1));
    }
    if (!l.empty() && l.back() == ',') fields.emplace_back();
    return fields;
  };
  while (std::getline(ss, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<std::string> fields = split(line);
    if (header.empty()) {
      header = fields;
      for (const std::string& name : required) {
        int at = -1;
        for (std::size_t i = 0; i < header.size(); ++i)
          if (header[i] == name) at = static_cast<int>(i);
        if (at < 0)
          throw_at(source, line_no,
                   "header: missing column '" + name +
                       "': a plateau-means file has axis,rate_dps,n,gx,gy,gz,sd_gx,sd_gy,sd_gz,wx,wy,wz");
        index.push_back(at);
      }
      for (const char* name : {"t_start_s", "t_end_s"}) {
        int at = -1;
        for (std::size_t i = 0; i < header.size(); ++i)
          if (header[i] == name) at = static_cast<int>(i);
        index.push_back(at);
      }
      continue;
    }
    if (fields.size() != header.size())
      throw_at(source, line_no,
               "expected " + std::to_string(header.size()) + " fields, found " + std::to_string(fields.size()) +
                   (fields.size() < header.size() ? " (a truncated line?)" : ""));
    auto number = [&](int column) {
      const std::string& f = fields[static_cast<std::size_t>(column)];
      double v = 0;
      const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
      if (r.ec != std::errc() || r.ptr != f.data() + f.size() || !std::isfinite(v))
        throw_at(
            source, line_no,
            "column '" + header[static_cast<std::size_t>(column)] + "': expected a finite number, found '" + f + "'");
      return v;
    };
    Plateau p;
    const std::string& axis = fields[static_cast<std::size_t>(index[0])];
    if (axis != "x" && axis != "y" && axis != "z")
      throw_at(source, line_no, "column 'axis': expected x, y or z, found '" + axis + "'");
    p.axis = axis[0] - 'x';
    p.rate_dps = number(index[1]);
    const double n = number(index[2]);
    if (n < 1 || n != std::floor(n)) throw_at(source, line_no, "column 'n': expected a sample count >= 1");
    p.n = static_cast<std::size_t>(n);
    for (int i = 0; i < 3; ++i) {
      p.raw_dps[i] = number(index[static_cast<std::size_t>(3 + i)]);
      p.raw_sd_dps[i] = number(index[static_cast<std::size_t>(6 + i)]);
      p.true_dps[i] = number(index[static_cast<std::size_t>(9 + i)]);
    }
    if (index[12] >= 0) p.t_start_s = number(index[12]);
    if (index[13] >= 0) p.t_end_s = number(index[13]);
    table.rows.push_back(p);
  }
  if (header.empty())
    throw_at(source, 0, "no header row: expected axis,rate_dps,n,gx,gy,gz,sd_gx,sd_gy,sd_gz,wx,wy,wz");
  if (table.rows.empty()) throw_at(source, 0, "no plateau rows after the header");
  return table;
}

PlateauTable read_means(const std::string& path) { return parse_means(read_text_file(path), path); }

}  // namespace gyrocal
