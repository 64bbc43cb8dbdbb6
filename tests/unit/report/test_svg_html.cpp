// The SVG plots and the HTML page of gyrocal report: ticks, escaping, the envelope of a long
// series, the page's locks (its Content-Security-Policy and the style sheet's hash).
#include <cmath>
#include <gtest/gtest.h>
#include <regex>
#include <string>
#include <vector>

#include "gyrocal/core/sha256.hpp"
#include "gyrocal/report/html.hpp"
#include "gyrocal/report/svg.hpp"

namespace gyrocal {
namespace {

TEST(Svg, TicksAreRoundNumbersCoveringTheRange) {
  EXPECT_EQ(svg::nice_ticks(0, 10), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(svg::nice_ticks(-75, 75, 6), (std::vector<double>{-60, -40, -20, 0, 20, 40, 60}));  // 1-2-5 steps
  const std::vector<double> t = svg::nice_ticks(0.0012, 0.0047);
  ASSERT_FALSE(t.empty());
  EXPECT_GE(t.front(), 0.0012);
  EXPECT_LE(t.back(), 0.0047);
  EXPECT_TRUE(svg::nice_ticks(1, 1).empty());
  EXPECT_TRUE(svg::nice_ticks(NAN, 1).empty());
  EXPECT_EQ(svg::log_ticks(0.01, 1000), (std::vector<double>{0.01, 0.1, 1, 10, 100, 1000}));
  EXPECT_EQ(svg::log_ticks(1, 10), (std::vector<double>{1, 2, 5, 10}));
  EXPECT_EQ(svg::tick_label(0.5, 0.25), "0.5");
  EXPECT_EQ(svg::tick_label(0.05, 0.01), "0.05");
  EXPECT_EQ(svg::tick_label(-50, 25), "-50");
}

TEST(Svg, TextIsEscapedAndBadBytesReplaced) {
  EXPECT_EQ(svg::escape("a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
  EXPECT_EQ(svg::escape("deg \xC2\xB0"), "deg \xC2\xB0");       // UTF-8 kept
  EXPECT_EQ(svg::escape("bad \xFF\x01"), "bad \xEF\xBF\xBD ");  // not UTF-8, a control character
}

TEST(Svg, ALongSeriesIsDrawnAsItsEnvelopeWithEveryExcursion) {
  std::vector<double> x, y;
  for (int k = 0; k < 200000; ++k) {
    x.push_back(k * 0.01);
    y.push_back(k == 123456 ? 50.0 : std::sin(k * 0.001));
  }
  svg::Plot p("A long log", "one spike", {"time (s)"}, {"rate (deg/s)"});
  p.line("gx", x, y, 0);
  const std::string s = p.render(720, 360);
  EXPECT_LT(s.size(), 40000u);  // 200 000 samples in a few kB
  // the spike is drawn: the y axis reaches 50 and the path goes near the top of the plot
  EXPECT_NE(s.find(">50<"), std::string::npos);
  EXPECT_NE(s.find("<title>A long log</title><desc>one spike</desc>"), std::string::npos);
  EXPECT_EQ(s, p.render(720, 360));  // deterministic
}

TEST(Svg, LogAxesLeaveOutWhatTheyCannotShow) {
  svg::Plot p("Allan", "", {"tau (s)", svg::Scale::log10}, {"adev (deg/s)", svg::Scale::log10});
  p.line("gx", {0.01, 0.1, 1, 10}, {0.1, 0.0, -1, 0.01}, 0);  // zero and negative: not on a log axis
  const std::string s = p.render();
  EXPECT_EQ(std::count(s.begin(), s.end(), 'L'), 1 + 0);  // two points kept: M then one L
  EXPECT_EQ(s.find("nan"), std::string::npos);
  EXPECT_EQ(s.find("inf"), std::string::npos);
}

TEST(Html, ThePageLocksEveryLoadAndAllowsItsOwnStyleByItsHash) {
  HtmlReport r("Report <1>");
  r.section("s", "Section");
  r.table({"caption", {"a", "b"}, {{text_cell("x"), number_cell(0.1 + 0.2)}}, "t"});
  const std::string page = r.render("Written now.");
  EXPECT_NE(page.find("<title>Report &lt;1&gt;</title>"), std::string::npos);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(page, m, std::regex("default-src 'none'; style-src 'sha256-([A-Za-z0-9+/=]+)'")));
  const std::size_t a = page.find("<style>") + 7, b = page.find("</style>");
  Sha256 h;
  h.update(page.substr(a, b - a));
  const std::array<std::uint8_t, 32> d = h.digest();
  // base64 of the digest's first three bytes is the hash's first four characters
  const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const unsigned v = (d[0] << 16) | (d[1] << 8) | d[2];
  const std::string first{table[v >> 18], table[(v >> 12) & 63], table[(v >> 6) & 63], table[v & 63]};
  EXPECT_EQ(m[1].str().substr(0, 4), first);
  EXPECT_EQ(m[1].str().size(), 44u);
  EXPECT_NE(page.find("data-value=\"0.30000000000000004\""), std::string::npos);  // the exact double
  EXPECT_NE(page.find("<a href=\"#s\">Section</a>"), std::string::npos);
  EXPECT_EQ(page.find("<script"), std::string::npos);
}

}  // namespace
}  // namespace gyrocal
