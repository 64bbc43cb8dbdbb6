// No text of the user's reaches gnuplot's command line as itself.
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "gyrocal/core/files.hpp"
#include "gyrocal/report/gnuplot.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(Gnuplot, StringsAreQuotedByteForByte) {
  EXPECT_EQ(gnuplot_string("out/nn-regression.png"), "\"out/nn-regression.png\"");
  const std::string hostile = "x'; system('touch INJECTED'); \"$`\\@\n";
  const std::string q = gnuplot_string(hostile);
  // Inside the quotes only plain bytes and octal escapes: no quote, backquote, '@', '$',
  // backslash but as an escape, no newline.
  for (std::size_t i = 1; i + 1 < q.size(); ++i) {
    const char c = q[i];
    EXPECT_TRUE(c != '"' && c != '\'' && c != '`' && c != '@' && c != '$' && c != '\n' && c != ';') << q;
    if (c == '\\') {
      ASSERT_LT(i + 3, q.size());
      for (int k = 1; k <= 3; ++k) EXPECT_TRUE(q[i + k] >= '0' && q[i + k] <= '7') << q;
      i += 3;
    }
  }
  EXPECT_NE(q.find("\\047"), std::string::npos);  // the apostrophe, in octal
  EXPECT_NE(q.find("\\012"), std::string::npos);  // the newline
}

TEST(Gnuplot, APlotOfAHostileNameIsMadeAndRunsNothing) {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / "gyrocal-test-gnuplot odd ' \" ; $ ` \\ \nname";
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string base = (d / "p'; system('touch INJECTED'); print '").string();
  GnuplotFiles files;
  files.data = {{base + ".dat", "1 1\n2 4\n3 9\n"}};
  files.pngs = {base + ".png"};
  files.script_path = base + ".gp";
  const std::string note = plot_with_gnuplot(files, [&](const PlotFileName& name) {
    return "set terminal pngcairo size 200,200\nset output " + name(files.pngs[0]) + "\nplot " +
           name(files.data[0].first) + " using 1:2 with lines title " + gnuplot_string(base) + "\n";
  });
  EXPECT_TRUE(fs::exists(base + ".dat"));
  EXPECT_TRUE(fs::exists(base + ".gp"));
  if (note.empty())
    EXPECT_GT(fs::file_size(base + ".png"), 0u);
  else
    EXPECT_NE(note.find("gnuplot"), std::string::npos) << note;
  EXPECT_FALSE(fs::exists("INJECTED"));
  EXPECT_FALSE(fs::exists(d / "INJECTED"));
  for (const auto& e : fs::directory_iterator(d)) EXPECT_FALSE(e.path().filename().string().starts_with(".gyrocal-"));
  fs::remove_all(d);
}

// A gnuplot that ends before reading its script: the writes fail with EPIPE, the program goes on,
// and neither the process's SIGPIPE disposition nor a pending SIGPIPE is left behind.
TEST(Gnuplot, AGnuplotThatEndsEarlyDoesNotEndTheProgram) {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / "gyrocal-test-gnuplot-early";
  fs::remove_all(d);
  fs::create_directories(d / "bin");
  {
    std::ofstream fake(d / "bin" / "gnuplot");
    fake << "#!/bin/sh\nexit 0\n";
  }
  fs::permissions(d / "bin" / "gnuplot", fs::perms::owner_all);
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path ? old_path : "";
  ::setenv("PATH", ((d / "bin").string() + ":" + saved).c_str(), 1);
  GnuplotFiles files;
  files.data = {{(d / "p.dat").string(), "1 1\n"}};
  files.pngs = {(d / "p.png").string()};
  files.script_path = (d / "p.gp").string();
  const std::string note = plot_with_gnuplot(files, [&](const PlotFileName&) {
    return std::string(8 << 20, '#') + "\n";  // far more than a pipe holds
  });
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_FALSE(note.empty());  // no PNG: said so
  struct sigaction now {};
  ASSERT_EQ(::sigaction(SIGPIPE, nullptr, &now), 0);
  EXPECT_EQ(now.sa_handler, SIG_DFL);
  sigset_t pending;
  sigpending(&pending);
  EXPECT_EQ(sigismember(&pending, SIGPIPE), 0);
  fs::remove_all(d);
}

}  // namespace
}  // namespace gyrocal
