#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/files.hpp"
#include "gyrocal/core/number_text.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/log/timing.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(Log, ColumnsInAnyOrderCommentsAndCrlf) {
  const std::string text =
      "# a comment\r\n"
      "gz, t ,gx,gy,temp,extra\r\n"
      "\r\n"
      "3,0.00,1,2,25.5,7\r\n"
      "# another comment\n"
      "-3,0.01,+1.5,-2e-3,25.5,8\n"
      "6,0.02,1,2,25.5,9";  // no final newline
  const RateLog log = parse_log(text, "mem.csv");
  ASSERT_EQ(log.rows(), 3u);
  EXPECT_EQ(log.names, (std::vector<std::string>{"gz", "t", "gx", "gy", "temp", "extra"}));
  EXPECT_EQ(log.t_s(), (std::vector<double>{0.0, 0.01, 0.02}));
  EXPECT_EQ(log.raw_dps(0), (std::vector<double>{1, 1.5, 1}));
  EXPECT_EQ(log.raw_dps(1), (std::vector<double>{2, -2e-3, 2}));
  EXPECT_EQ(log.raw_dps(2), (std::vector<double>{3, -3, 6}));
  EXPECT_FALSE(log.has_true_rate());
  EXPECT_EQ(log.line_of(0), 4u);
  EXPECT_EQ(log.line_of(1), 6u);
  EXPECT_EQ(log.line_of(2), 7u);
}

TEST(Log, RawCountsAreScaledBySensitivity) {
  LogReadOptions o;
  o.gyro_lsb_per_dps = 131;
  const RateLog log = parse_log("t,gx,gy,gz,wx\n0,131,-262,0,5\n", "mem.csv", o);
  EXPECT_DOUBLE_EQ(log.raw_dps(0)[0], 1.0);
  EXPECT_DOUBLE_EQ(log.raw_dps(1)[0], -2.0);
  EXPECT_EQ(log.column("wx")[0], 5.0);  // only the gyro columns are counts
}

TEST(Log, EveryMalformedInputNamesFileLineAndExpectation) {
  test::expect_error([] { parse_log("t,gx,gy\n0,1,2\n", "a.csv"); }, {"a.csv:1:", "missing column(s) gz"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,2,3\n0.01,1,abc,3\n", "b.csv"); },
                     {"b.csv:3:", "column 'gy'", "expected a number, found 'abc'"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,2,3\n0.01,1,nan,3\n", "c.csv"); },
                     {"c.csv:3:", "column 'gy'", "finite number", "nan"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,2,3\n0.01,1,inf,3\n", "c.csv"); }, {"c.csv:3:", "finite"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,2,3\n0.01,1,2\n", "d.csv"); },
                     {"d.csv:3:", "expected 4 fields", "found 3", "truncated"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,2,3\n0.01,1,2,3,4\n", "d.csv"); }, {"d.csv:3:", "found 5"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,2,3\n0.02,1,2,3\n# c\n0.01,1,2,3\n", "e.csv"); },
                     {"e.csv:5:", "time goes back"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,2,3\n0,1,2,3\n", "e.csv"); }, {"e.csv:3:", "repeats"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,,3\n", "f.csv"); }, {"f.csv:2:", "an empty field"});
  test::expect_error([] { parse_log("t,gx,gy,gz\n", "g.csv"); }, {"g.csv", "no data rows"});
  test::expect_error([] { parse_log("# only a comment\n", "h.csv"); }, {"h.csv", "no header row"});
  test::expect_error([] { parse_log("t,gx,gx,gz\n", "i.csv"); }, {"i.csv:1:", "'gx' appears twice"});
  test::expect_error([] { read_log("/nonexistent/log.csv"); }, {"/nonexistent/log.csv", "cannot open"});
}

std::string big_log_text(std::size_t rows) {
  std::string text = "t,gx,gy,gz,wx,wy,wz\n";
  for (std::size_t r = 0; r < rows; ++r) {
    if (r % 1000 == 7) text += "# comment\n";
    const double t = static_cast<double>(r) * 0.01;
    append_number(text, t);
    text += ",";
    append_number(text, std::sin(t) * 3.0);
    text += ",-0.25,";
    append_number(text, 1e-3 * static_cast<double>(r % 97));
    text += ",0,0,0\n";
  }
  return text;
}

TEST(Log, ParallelParseGivesTheSameLogAndLineNumbers) {
  const std::string text = big_log_text(200000);  // over the 4 MiB parallel threshold
  ASSERT_GT(text.size(), std::size_t(4) << 20);
  LogReadOptions one, four;
  one.threads = 1;
  four.threads = 4;
  const RateLog a = parse_log(text, "big.csv", one);
  const RateLog b = parse_log(text, "big.csv", four);
  ASSERT_EQ(a.rows(), 200000u);
  EXPECT_EQ(a.columns, b.columns);
  for (std::size_t r : {0ul, 7ul, 8ul, 123456ul, 199999ul}) EXPECT_EQ(a.line_of(r), b.line_of(r)) << r;
  EXPECT_EQ(a.line_of(199999), 2 + 199999 + 200u);  // header, rows, one comment per 1000 rows
  // An error late in the file is reported on its own line by every parser.
  std::string bad = text;
  const std::size_t at = bad.rfind("\n", bad.size() - 2) + 1;  // start of the last row
  bad[at] = 'x';
  const std::string expected_line = "big.csv:" + std::to_string(a.line_of(199999)) + ":";
  test::expect_error([&] { parse_log(bad, "big.csv", one); }, {expected_line, "column 't'"});
  test::expect_error([&] { parse_log(bad, "big.csv", four); }, {expected_line, "column 't'"});
}

// Found by fuzzing: a LogReader whose constructor refused the header left its file open.
TEST(Log, RefusedStreamLeavesNoFileOpen) {
  const std::string path = (std::filesystem::temp_directory_path() / "gyrocal-test-badheader.csv").string();
  write_text_file(path, "t,gx,gy\n0,1,2\n");
  const auto open_files = [] {
    return std::distance(std::filesystem::directory_iterator("/proc/self/fd"), std::filesystem::directory_iterator{});
  };
  const auto before = open_files();
  for (int i = 0; i < 50; ++i) EXPECT_THROW(LogReader reader(path), Error);
  EXPECT_EQ(open_files(), before);
  std::filesystem::remove(path);
}

// The reliability campaign's number syntax: '+-5' refused, underflow read as 0, a BOM skipped,
// and a header's error message clipped.
TEST(Log, OneNumberSyntaxAndClippedMessages) {
  test::expect_error([] { parse_log("t,gx,gy,gz\n0,1,+-5,3\n0.01,1,2,3\n", "pm.csv"); }, {"pm.csv:2", "'+-5'"});
  const RateLog tiny = parse_log("t,gx,gy,gz\n0,1e-400,2,3\n0.01,1,2,3\n", "tiny.csv");
  EXPECT_EQ(tiny.raw_dps(0)[0], 0.0);
  const RateLog bom = parse_log("\xef\xbb\xbft,gx,gy,gz\n0,1,2,3\n0.01,1,2,3\n", "bom.csv");
  EXPECT_EQ(bom.rows(), 2u);
  std::string wide(100000, 'x');
  try {
    parse_log(wide + "\n", "wide.csv");
    ADD_FAILURE() << "a header without t,gx,gy,gz was accepted";
  } catch (const Error& e) {
    EXPECT_LT(std::string(e.what()).size(), 400u);
  }
  test::expect_error([] { parse_log("t,gx,gy,gz,gx\n0,1,2,3,4\n", "dup.csv"); }, {"dup.csv:1", "'gx' appears twice"});
}

TEST(Log, StreamingReaderMatchesTheWholeFileRead) {
  const auto dir = test::temp_dir("stream");
  const auto path = (dir / "log.csv").string();
  test::write_file(path, big_log_text(120000));
  const RateLog whole = read_log(path);
  LogReader reader(path);
  RateLog block;
  std::vector<std::vector<double>> columns(whole.names.size());
  std::size_t blocks = 0;
  while (reader.next(block)) {
    ++blocks;
    for (std::size_t c = 0; c < columns.size(); ++c)
      columns[c].insert(columns[c].end(), block.columns[c].begin(), block.columns[c].end());
  }
  EXPECT_GT(blocks, 2u);
  EXPECT_EQ(columns, whole.columns);
}

// Rows skipped without being read leave the reader where reading them would: at the same row,
// with its line number, past comments, blank lines, indented rows and CRLF endings, within a
// buffer and across its refills. A second reader started at a mark of the first reads on from
// there, in blocks as small as it asks. A log read with a time window is neither skipped nor
// marked.
TEST(Log, SkippedRowsLeaveTheReaderWhereReadingThemWould) {
  const auto dir = test::temp_dir("skip");
  const auto path = (dir / "log.csv").string();
  std::string text = "# a comment\nt,gx,gy,gz\n";
  std::vector<std::size_t> line_of_row;
  std::size_t line = 3;
  for (int r = 0; r < 200000; ++r) {
    if (r % 9000 == 17) text += "# a comment\n", ++line;
    if (r % 13000 == 5) text += "\n", ++line;
    if (r % 11000 == 3) text += "   \r\n", ++line;
    text += fmt::format("{}{},{},0,0{}", r % 7000 == 1 ? "  " : "", 0.01 * r, r, r % 7000 == 1 ? "\r\n" : "\n");
    line_of_row.push_back(line++);
  }
  test::write_file(path, text);
  for (const std::size_t first : {std::size_t{0}, std::size_t{1}, std::size_t{17}, std::size_t{9017},
                                  std::size_t{65537}, std::size_t{150003}, std::size_t{199999}}) {
    LogReader reader(path);
    std::size_t skipped = 0;
    ASSERT_TRUE(reader.skip_rows(first, skipped));
    EXPECT_EQ(skipped, first);
    RateLog block;
    ASSERT_TRUE(reader.next(block)) << first;
    EXPECT_EQ(block.raw_dps(0).front(), static_cast<double>(first));
    EXPECT_EQ(block.line_of(0), line_of_row[first]) << first;
  }
  {  // skips in turn, with reads between them, and past the end
    LogReader reader(path);
    RateLog block;
    std::size_t skipped = 0, at = 0;
    ASSERT_TRUE(reader.skip_rows(1000, skipped));
    at += skipped;
    ASSERT_TRUE(reader.next(block));
    EXPECT_EQ(block.raw_dps(0).front(), static_cast<double>(at));
    at += block.rows();
    ASSERT_TRUE(reader.skip_rows(30000, skipped));
    at += skipped;
    ASSERT_TRUE(reader.next(block));
    EXPECT_EQ(block.raw_dps(0).front(), static_cast<double>(at));
    at += block.rows();
    ASSERT_TRUE(reader.skip_rows(1000000, skipped));
    EXPECT_EQ(at + skipped, 200000u);
    EXPECT_FALSE(reader.next(block));
  }
  {  // a second reader started where the first's blocks ended, in small blocks, then skipping
    LogReader first(path);
    first.set_block_bytes(std::size_t{256} << 10);
    RateLog block;
    std::vector<std::pair<std::size_t, LogReader::Mark>> marks;
    std::size_t rows = 0;
    while (first.next(block)) {
      rows += block.rows();
      LogReader::Mark m;
      ASSERT_TRUE(first.mark(m));
      marks.emplace_back(rows, m);
    }
    ASSERT_GT(marks.size(), 10u);
    for (std::size_t k = marks.size() - 1; k-- > 0;) {  // backwards too: a mark is a place, not a step
      LogReader second(path);
      second.set_block_bytes(4096);
      ASSERT_TRUE(second.seek(marks[k].second));
      ASSERT_TRUE(second.next(block));
      EXPECT_LT(block.rows(), 500u);  // 4 KiB of rows of 11 bytes or more, where 2 MiB is the default
      EXPECT_EQ(block.raw_dps(0).front(), static_cast<double>(marks[k].first));
      EXPECT_EQ(block.line_of(0), line_of_row[marks[k].first]);
      const std::size_t next_row = marks[k].first + block.rows() + 777;
      std::size_t skipped = 0;
      ASSERT_TRUE(second.skip_rows(777, skipped));
      ASSERT_EQ(skipped, 777u);
      ASSERT_TRUE(second.next(block));
      EXPECT_EQ(block.raw_dps(0).front(), static_cast<double>(next_row));
      EXPECT_EQ(block.line_of(0), line_of_row[next_row]);
    }
  }
  LogReadOptions windowed;
  windowed.start_s = 10;
  LogReader reader(path, windowed);
  std::size_t skipped = 0;
  EXPECT_FALSE(reader.skip_rows(10, skipped));
  EXPECT_EQ(skipped, 0u);
  LogReader::Mark m;
  EXPECT_FALSE(reader.mark(m));
  EXPECT_FALSE(reader.seek(m));
}

TEST(Log, NumbersReadExactlyAsFromChars) {
  // Decimal forms a log may hold, each checked bit for bit against std::from_chars.
  std::vector<std::string> fields;
  Rng rng(3, Stream::user);
  char buffer[64];
  for (int k = 0; k < 20000; ++k) {
    const double x = (rng.uniform() - 0.5) * std::pow(10.0, static_cast<int>(rng.uniform() * 12) - 6);
    auto r = std::to_chars(buffer, buffer + sizeof buffer, x);  // shortest
    fields.emplace_back(buffer, r.ptr);
    r = std::to_chars(buffer, buffer + sizeof buffer, x, std::chars_format::fixed, k % 9);
    fields.emplace_back(buffer, r.ptr);
    r = std::to_chars(buffer, buffer + sizeof buffer, x, std::chars_format::general, 15 + k % 3);
    fields.emplace_back(buffer, r.ptr);
  }
  for (const char* special : {"0", "-0", "1.", ".5", "-.25", "123456789012345", "1234567890123456", "0.000000000000001",
                              "9007199254740993", "1e-300", "2.2250738585072014e-308", "-7.5E+3"})
    fields.emplace_back(special);
  std::string text = "t,gx,gy,gz\n";
  for (std::size_t k = 0; k < fields.size(); ++k) text += std::to_string(k) + "," + fields[k] + ",0,0\n";
  const RateLog log = parse_log(text, "numbers.csv");
  ASSERT_EQ(log.rows(), fields.size());
  for (std::size_t k = 0; k < fields.size(); ++k) {
    double expected = 0;
    std::from_chars(fields[k].data(), fields[k].data() + fields[k].size(), expected);
    if (fields[k] == ".5" || fields[k] == "-.25" || fields[k] == "1.") expected = std::stod(fields[k]);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(log.raw_dps(0)[k]), std::bit_cast<std::uint64_t>(expected)) << fields[k];
  }
}

TEST(Log, WrittenNumbersReadBackExactly) {
  Rng rng(4, Stream::user);
  std::vector<double> values = {0.0, -0.0,       1e-6,   -1e-6,  5e-7,  0.1, 0.30000000000000004, 8999999999.999999,
                                9e9, 123.456789, -250.0, 1e-300, 2.5e15};
  for (int k = 0; k < 50000; ++k) {
    const double x = (rng.uniform() - 0.5) * std::pow(10.0, static_cast<int>(rng.uniform() * 14) - 6);
    values.push_back(x);
    values.push_back(std::round(x * 1e6) / 1e6);  // the written form of simulated and compensated rates
    values.push_back(std::round(x * 1e2) / 1e2);
  }
  for (double v : values) {
    std::string text;
    append_csv_number(text, v);
    double back = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), back);
    ASSERT_EQ(r.ptr, text.data() + text.size()) << text;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(v)) << text;
  }
  std::string short_form;
  append_csv_number(short_form, -12.5);
  EXPECT_EQ(short_form, "-12.5");
}

TEST(Log, WriteThenReadIsExact) {
  const auto dir = test::temp_dir("roundtrip");
  RateLog log;
  log.add_column("t", {0.0, 0.1, 0.30000000000000004});
  log.add_column("gx", {1.0 / 3.0, -2.5e-300, 123456789.123456789});
  log.add_column("gy", {0, -0.0, 1e-7});
  log.add_column("gz", {std::nextafter(1.0, 2.0), -1, 2});
  const auto path = (dir / "log.csv").string();
  write_log(path, log, "a comment\nover two lines");
  const RateLog back = read_log(path);
  EXPECT_EQ(back.names, log.names);
  EXPECT_EQ(back.columns, log.columns);
}

TEST(Log, AWriterFedInBlocksWritesTheBytesOfOneWrite) {
  const RateLog log = parse_log(big_log_text(70000), "big.csv");
  const auto dir = test::temp_dir("writer-blocks");
  write_log((dir / "once.csv").string(), log, "a comment");
  LogWriter writer((dir / "blocks.csv").string(), log.names, "a comment");
  for (std::size_t first = 0; first < log.rows(); first += 9999) {  // blocks that are not the writer's
    RateLog block;
    for (std::size_t c = 0; c < log.names.size(); ++c) {
      const auto& column = log.columns[c];
      block.add_column(
          log.names[c],
          std::vector<double>(column.begin() + static_cast<std::ptrdiff_t>(first),
                              column.begin() + static_cast<std::ptrdiff_t>(std::min(first + 9999, log.rows()))));
    }
    writer.write(block);
  }
  writer.commit();
  EXPECT_EQ(writer.rows(), log.rows());
  EXPECT_EQ(read_text_file((dir / "blocks.csv").string()), read_text_file((dir / "once.csv").string()));
}

TEST(AtomicFile, NothingIsLeftWhenNotCommitted) {
  const auto dir = test::temp_dir("atomic");
  const auto path = (dir / "out.csv").string();
  test::write_file(path, "old contents\n");
  {
    AtomicFile f(path);
    f.write("half a fi");
  }  // destroyed without commit, as when an error is thrown
  EXPECT_EQ(read_text_file(path), "old contents\n");
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1u);  // no temporary file left behind
  write_text_file(path, "new\n");
  EXPECT_EQ(read_text_file(path), "new\n");
  test::expect_error([] { AtomicFile f("/nonexistent-dir/out.csv"); }, {"/nonexistent-dir/out.csv", "cannot open"});
}

// --start-s and --end-s: the rows from and to so many seconds after the first sample, in the whole
// read and in the stream, with the file lines of the rows kept true.
TEST(LogWindow, KeepsTheRowsBetweenItsTimesAndTheirLines) {
  const auto dir = test::temp_dir("window");
  std::string text = "# a comment\nt,gx,gy,gz\n";
  for (int r = 0; r < 5000; ++r) {
    text += fmt::format("{},{},0,0\n", 100 + 0.01 * r, r);
    if (r == 2500) text += "# a comment in the middle\n";
  }
  test::write_file(dir / "log.csv", text);
  LogReadOptions o;
  o.start_s = 20;
  o.end_s = 30.005;
  const RateLog whole = read_log((dir / "log.csv").string(), o);
  ASSERT_EQ(whole.rows(), 1001u);
  EXPECT_DOUBLE_EQ(whole.raw_dps(0).front(), 2000);
  EXPECT_DOUBLE_EQ(whole.raw_dps(0).back(), 3000);
  EXPECT_EQ(whole.line_of(0), 2003u);     // row 2000 of the file: two header lines before it
  EXPECT_EQ(whole.line_of(1000), 3004u);  // after the comment in the middle
  LogReader reader((dir / "log.csv").string(), o);
  RateLog block;
  std::vector<double> streamed;
  while (reader.next(block)) streamed.insert(streamed.end(), block.raw_dps(0).begin(), block.raw_dps(0).end());
  EXPECT_EQ(streamed, whole.raw_dps(0));
  o.start_s = 60;
  o.end_s = INFINITY;
  test::expect_error([&] { read_log((dir / "log.csv").string(), o); }, {"no rows from 60 s", "the log spans 49.99 s"});
  o.start_s = -1;
  test::expect_error([&] { read_log((dir / "log.csv").string(), o); }, {"--start-s"}, ErrorKind::usage);
}

// Channels no sensor gives are warned of; a sensor's ordinary output is not.
TEST(ChannelCheck, WarnsOfConstantImpossibleAndSaturatedChannels) {
  RateLog log;
  log.source = "x.csv";
  log.names = {"t", "gx", "gy", "gz", "ax", "ay", "az"};
  log.columns.assign(7, {});
  Rng rng(3, Stream::user);
  for (int r = 0; r < 2000; ++r) {
    log.columns[0].push_back(0.01 * r);
    log.columns[1].push_back(7505.75);                                   // rad/s read as deg/s, constant
    log.columns[2].push_back(r % 200 < 50 ? 250.0 : 10 * rng.normal());  // saturated on 500 samples
    log.columns[3].push_back(r == 7 ? -9000.0 : 0.01 * rng.normal());    // one impossible sample
    log.columns[4].push_back(0.01 * rng.normal());
    log.columns[5].push_back(0.01 * rng.normal());
    log.columns[6].push_back(std::round((9.81 + 0.01 * rng.normal()) * 100) / 100);  // quantised, not stuck
  }
  ChannelCheck check;
  check.add(log);
  const std::vector<std::string> w = check.warnings("x.csv");
  ASSERT_EQ(w.size(), 3u) << (w.empty() ? "" : w[0]);
  EXPECT_NE(w[0].find("gx is 7505.75 deg/s on every one of its 2000 samples"), std::string::npos) << w[0];
  EXPECT_NE(w[1].find("gy sits at 250 deg/s on 500 samples: saturated"), std::string::npos) << w[1];
  EXPECT_NE(w[2].find("gz reaches 9000 deg/s, beyond any MEMS gyro's range"), std::string::npos) << w[2];
}

// The sample clock: nominal from the median, gaps of more than 1.5 intervals, jitter about it.
TEST(SampleClock, FindsGapsAndMeasuresJitterAgainstTheNominalRate) {
  std::vector<double> t;
  Rng rng(4, Stream::user);
  double now = 5;
  for (int r = 0; r < 1000; ++r) {
    t.push_back(now);
    now += (r == 0 ? 0.5 : r == 600 ? 0.03 : 0.01) + 0.001 * (rng.uniform() - 0.5);  // a start gap, a dropout
  }
  SampleClock clock;
  std::vector<std::size_t> breaks = clock.add({t.begin(), t.begin() + 500});
  const std::vector<std::size_t> more = clock.add({t.begin() + 500, t.end()});
  EXPECT_NEAR(clock.nominal_s(), 0.01, 1e-3);
  EXPECT_EQ(breaks, (std::vector<std::size_t>{1}));
  EXPECT_EQ(more, (std::vector<std::size_t>{101}));
  EXPECT_EQ(clock.gaps(), 2u);
  EXPECT_GT(clock.jitter_rms(), 0.01);
  EXPECT_LT(clock.jitter_max(), 0.06);
  EXPECT_NE(clock.describe().find("2 gaps"), std::string::npos) << clock.describe();
}

// A serial capture: the temperature first, no header, no time column, raw counts.
TEST(Log, ACaptureWithoutHeaderOrTimeIsReadByItsColumnsAndRate) {
  LogReadOptions o;
  o.columns = {"temp", "ax", "ay", "az", "gx", "gy", "gz"};
  o.rate_hz = 200;
  o.gyro_lsb_per_dps = 131;
  o.temp_lsb_per_c = 340;
  o.temp_offset_c = 36.53;
  o.validate();
  const RateLog log = parse_log("# capture\n-3400,0,0,16384,131,-262,0\n-3060,0,0,16384,0,0,131\n", "cap.csv", o);
  EXPECT_EQ(log.names.back(), "t");
  EXPECT_EQ(log.t_s()[1], 1.0 / 200);
  EXPECT_DOUBLE_EQ(log.column("temp")[0], -10 + 36.53);
  EXPECT_DOUBLE_EQ(log.raw_dps(1)[0], -2.0);
  EXPECT_EQ(log.line_of(1), 3u);
  // Streamed in blocks of a few rows, the times run on from block to block.
  const auto path = test::temp_dir("capture") / "cap.csv";
  std::string text;
  for (int k = 0; k < 30000; ++k) text += std::to_string(100 + k % 7) + ",1,2,3\n";
  test::write_file(path, text);
  LogReadOptions s;
  s.columns = {"temp", "gx", "gy", "gz"};
  s.rate_hz = 100;
  LogReader reader(path.string(), s);
  reader.set_block_bytes(256);
  RateLog block;
  std::size_t rows = 0, blocks = 0;
  while (reader.next(block)) {
    for (std::size_t r = 0; r < block.rows(); ++r)
      EXPECT_DOUBLE_EQ(block.t_s()[r], static_cast<double>(rows + r) / 100);
    rows += block.rows();
    ++blocks;
  }
  EXPECT_EQ(rows, 30000u);
  EXPECT_GT(blocks, 2u);
  // rad/s read as deg/s.
  LogReadOptions r;
  r.gyro_dps_per_unit = 180 / kPi;
  EXPECT_NEAR(parse_log("t,gx,gy,gz\n0,1,0,0\n", "r.csv", r).raw_dps(0)[0], 57.29577951308232, 1e-12);
}

TEST(Log, ACaptureReadWronglyIsRefusedWithTheFlagThatFixesIt) {
  LogReadOptions o;
  o.columns = {"t", "gx", "gy", "gz"};
  test::expect_error([&] { parse_log("t,gx,gy,gz\n0,1,2,3\n", "h.csv", o); }, {"h.csv:1:", "header row of its own"});
  test::expect_error([] { parse_log("0,1,2,3\n", "n.csv"); }, {"n.csv:1:", "--columns"});
  LogReadOptions bad;
  bad.columns = {"temp", "gx", "gy"};
  const ErrorKind usage = ErrorKind::usage;
  test::expect_error([&] { bad.validate(); }, {"--columns", "gx, gy and gz"}, usage);
  bad.columns = {"gx", "gy", "gz"};
  test::expect_error([&] { bad.validate(); }, {"--rate-hz"}, usage);
  bad.columns = {"gx", "gx", "gy", "gz"};
  test::expect_error([&] { bad.validate(); }, {"named twice"}, usage);
  LogReadOptions t;
  t.temp_lsb_per_c = 340;
  test::expect_error([&] { parse_log("t,gx,gy,gz\n0,1,2,3\n", "t.csv", t); }, {"--temp-lsb-per-c", "no temp column"},
                     usage);
  t.temp_offset_c = 5;
  t.temp_lsb_per_c = 0;
  test::expect_error([&] { t.validate(); }, {"--temp-offset-c"}, usage);
}

}  // namespace
}  // namespace gyrocal
