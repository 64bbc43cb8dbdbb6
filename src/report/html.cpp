// The self-contained HTML page (include/gyrocal/report/html.hpp).
#include "gyrocal/report/html.hpp"

#include <array>
#include <cmath>
#include <fmt/format.h>
#include <utility>

#include "gyrocal/core/number_text.hpp"
#include "gyrocal/core/sha256.hpp"

namespace gyrocal {

namespace {

// The page's one style sheet: system fonts, tables that scroll on a phone, plots that scale,
// and print rules (no page break inside a figure or a table row).
constexpr const char* kStyle =
    "body{font:15px/1.45 system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;color:#111;"
    "max-width:60rem;margin:0 auto;padding:0 1rem 3rem}"
    "h1{font-size:1.5rem;margin:1.2rem 0 .3rem}h2{font-size:1.2rem;margin:2rem 0 .5rem;border-bottom:1px solid #ccc}"
    "nav ol{columns:2;padding-left:1.4rem}a{color:#0060a0}"
    ".scroll{overflow-x:auto}table{border-collapse:collapse;margin:.6rem 0;font-variant-numeric:tabular-nums}"
    "caption{text-align:left;font-weight:600;padding:.2rem 0}th,td{border:1px solid #ccc;padding:.15rem .45rem;"
    "text-align:right;white-space:nowrap}th{background:#f2f2f2}td.t{text-align:left}"
    "figure{margin:1rem 0}figcaption{font-size:.9rem;color:#333}svg.plot{width:100%;height:auto;max-width:48rem;"
    "font:12px system-ui,'DejaVu Sans',sans-serif}svg .g{stroke:#e3e3e3}svg .f{fill:none;stroke:#555}"
    "svg .pt{font-weight:600;font-size:13px}pre{background:#f6f6f6;padding:.5rem;overflow-x:auto;font-size:.85rem}"
    ".w{background:#fff4e0;border-left:4px solid #D55E00;padding:.3rem .6rem;margin:.4rem 0}.gen{color:#555}"
    "@media (max-width:600px){body{font-size:14px;padding:0 .5rem 2rem}nav ol{columns:1}th,td{padding:.1rem .3rem;"
    "font-size:.85rem}}"
    "@media print{body{max-width:none;font-size:10pt}nav{display:none}figure,tr{break-inside:avoid}"
    "h2{break-after:avoid}a{color:inherit}}"
    "@page{margin:15mm}";

std::string base64(const std::array<std::uint8_t, 32>& bytes) {
  static const char* const kTable = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (bytes[i] << 16) | (bytes[i + 1] << 8) | bytes[i + 2];
    for (int k = 3; k >= 0; --k) out += kTable[(v >> (6 * k)) & 63];
  }
  const unsigned v = (bytes[i] << 16) | (bytes[i + 1] << 8);  // 32 bytes: two left, one '='
  out += kTable[(v >> 18) & 63];
  out += kTable[(v >> 12) & 63];
  out += kTable[(v >> 6) & 63];
  out += '=';
  return out;
}

}  // namespace

HtmlCell number_cell(double value, int significant) {
  if (!std::isfinite(value)) return {std::isnan(value) ? "-" : value > 0 ? "inf" : "-inf", std::nullopt};
  return {fmt::format("{:.{}g}", value, significant), value};
}

HtmlCell text_cell(std::string text) { return {std::move(text), std::nullopt}; }

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {}

void HtmlReport::section(const std::string& id, const std::string& title) {
  if (open_) body_ += "</section>\n";
  toc_.emplace_back(id, title);
  body_ += fmt::format("<section id=\"{}\"><h2>{}</h2>\n", svg::escape(id), svg::escape(title));
  open_ = true;
}

void HtmlReport::paragraph(const std::string& text) { body_ += "<p>" + svg::escape(text) + "</p>\n"; }

void HtmlReport::warning(const std::string& text) { body_ += "<p class=\"w\">" + svg::escape(text) + "</p>\n"; }

void HtmlReport::code(const std::string& text) { body_ += "<pre>" + svg::escape(text) + "</pre>\n"; }

void HtmlReport::table(const HtmlTable& t) {
  ++tables_;
  body_ += "<div class=\"scroll\"><table";
  if (!t.id.empty()) body_ += " data-table=\"" + svg::escape(t.id) + "\"";
  body_ += ">";
  if (!t.caption.empty()) body_ += "<caption>" + svg::escape(t.caption) + "</caption>";
  body_ += "<thead><tr>";
  for (const std::string& h : t.header) body_ += "<th scope=\"col\">" + svg::escape(h) + "</th>";
  body_ += "</tr></thead><tbody>\n";
  for (const std::vector<HtmlCell>& row : t.rows) {
    body_ += "<tr>";
    for (const HtmlCell& c : row) {
      if (c.value) {
        std::string v;
        append_number(v, *c.value);
        body_ += fmt::format("<td data-value=\"{}\">{}</td>", v, svg::escape(c.text));
      } else {
        body_ += "<td class=\"t\">" + svg::escape(c.text) + "</td>";
      }
    }
    body_ += "</tr>\n";
  }
  body_ += "</tbody></table></div>\n";
}

void HtmlReport::plot(const svg::Plot& plot, const std::string& caption, int width, int height) {
  ++plots_;
  body_ += "<figure>" + plot.render(width, height) + "<figcaption>" + svg::escape(caption) + "</figcaption></figure>\n";
}

std::string HtmlReport::render(const std::string& generated) const {
  static const std::string style_hash = [] {  // of a constant: computed once
    Sha256 h;
    h.update(kStyle);
    return base64(h.digest());
  }();
  std::string o = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n";
  o += fmt::format(
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'sha256-{}'; "
      "base-uri 'none'; form-action 'none'\">\n",
      style_hash);
  o += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  o += "<meta name=\"generator\" content=\"gyrocal\">\n";
  o += "<title>" + svg::escape(title_) + "</title>\n<style>" + std::string(kStyle) + "</style>\n</head><body>\n";
  o += "<h1>" + svg::escape(title_) + "</h1>\n<p class=\"gen\">" + svg::escape(generated) + "</p>\n";
  o += "<nav><h2>Contents</h2><ol>";
  for (const auto& [id, title] : toc_)
    o += fmt::format("<li><a href=\"#{}\">{}</a></li>", svg::escape(id), svg::escape(title));
  o += "</ol></nav>\n";
  o += body_;
  if (open_) o += "</section>\n";
  o += "</body></html>\n";
  return o;
}

}  // namespace gyrocal
