// Outputs: all or none, never over an input, devices and FIFOs in place, symlinks and permission
// bits kept; the one number syntax of files and flags.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sys/stat.h>
#include <unistd.h>

#include "gyrocal/core/files.hpp"
#include "gyrocal/core/text.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

namespace fs = std::filesystem;

struct Folder {
  fs::path path;
  explicit Folder(const std::string& name) : path(fs::temp_directory_path() / name) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Folder() { fs::remove_all(path); }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
  std::size_t temporaries() const {
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(path)) n += e.path().filename().string().starts_with(".gyrocal-");
    return n;
  }
};

std::string contents(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(OutputBatch, WritesAllFilesOrNone) {
  const Folder d("gyrocal-test-batch");
  write_text_file(d / "b.txt", "old b");
  {
    OutputBatch batch;
    write_text_file(d / "a.txt", "new a");
    write_text_file(d / "b.txt", "new b");
    EXPECT_FALSE(fs::exists(d / "a.txt"));  // nothing in place before the batch commits
    EXPECT_EQ(contents(d / "b.txt"), "old b");
    EXPECT_EQ(d.temporaries(), 2u);
  }  // no commit: a failed run
  EXPECT_FALSE(fs::exists(d / "a.txt"));
  EXPECT_EQ(contents(d / "b.txt"), "old b");
  EXPECT_EQ(d.temporaries(), 0u);
  {
    OutputBatch batch;
    write_text_file(d / "a.txt", "new a");
    {
      OutputBatch inner;  // joins the outer one
      write_text_file(d / "b.txt", "new b");
      inner.commit();
    }
    EXPECT_EQ(contents(d / "b.txt"), "old b");
    batch.commit();
  }
  EXPECT_EQ(contents(d / "a.txt"), "new a");
  EXPECT_EQ(contents(d / "b.txt"), "new b");
  EXPECT_EQ(d.temporaries(), 0u);
}

TEST(OutputBatch, FoldersMadeForAFailedRunAreRemoved) {
  const Folder d("gyrocal-test-batch-folder");
  {
    OutputBatch batch;
    make_output_folder(d / "x/y");
    write_text_file(d / "x/y/f.txt", "f");
  }
  EXPECT_FALSE(fs::exists(d / "x"));
}

TEST(AtomicFile, AnInputIsNeverReplaced) {
  const Folder d("gyrocal-test-inputs");
  write_text_file(d / "in.csv", "data");
  fs::create_symlink(d / "in.csv", d / "link.csv");
  fs::create_hard_link(d / "in.csv", d / "hard.csv");
  test::expect_error([&] { check_outputs({d / "in.csv"}, {d / "link.csv"}); }, {"inputs are never overwritten"},
                     ErrorKind::usage);
  test::expect_error([&] { check_outputs({d / "in.csv"}, {d / "hard.csv"}); }, {"inputs are never overwritten"},
                     ErrorKind::usage);
  test::expect_error(
      [&] {
        check_outputs({}, {d / "n.json", d.path.string() + "/./n.json"});
      },
      {"are one file"}, ErrorKind::usage);
  test::expect_error([&] { check_outputs({}, {"-", "-"}); }, {"standard output"}, ErrorKind::usage);
  EXPECT_NO_THROW(check_outputs({d / "in.csv"}, {d / "other.csv", "-", ""}));
  // Within a run, what was read is refused as an output, also when derived from another name.
  OutputBatch batch;
  read_text_file(d / "in.csv");
  test::expect_error([&] { AtomicFile f(d / "hard.csv"); }, {"is an input of this run"}, ErrorKind::usage);
  EXPECT_EQ(contents(d / "in.csv"), "data");
}

TEST(AtomicFile, SymlinksDevicesAndModesAreKept) {
  const Folder d("gyrocal-test-kinds");
  write_text_file(d / "target.json", "old");
  ::chmod((d / "target.json").c_str(), 0640);
  fs::create_symlink("target.json", d / "link.json");
  write_text_file(d / "link.json", "new");
  EXPECT_TRUE(fs::is_symlink(d / "link.json"));
  EXPECT_EQ(contents(d / "target.json"), "new");
  struct stat st {};
  ASSERT_EQ(::stat((d / "target.json").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
  // A character device is written in place.
  write_text_file("/dev/null", "discarded");
  ASSERT_EQ(::stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  // A folder is no file to write.
  test::expect_error([&] { AtomicFile f(d.path.string()); }, {"is a folder"}, ErrorKind::usage);
  // A name of 255 bytes (NAME_MAX) is written: the temporary name does not grow with it.
  const std::string longest(255, 'p');
  write_text_file(d / longest, "x");
  EXPECT_EQ(contents(d / longest), "x");
  EXPECT_EQ(d.temporaries(), 0u);
}

TEST(ParseFinite, OneSyntaxForFilesAndFlags) {
  EXPECT_EQ(parse_finite("1.5"), 1.5);
  EXPECT_EQ(parse_finite("+1"), 1.0);
  EXPECT_EQ(parse_finite("-2e3"), -2000.0);
  EXPECT_EQ(parse_finite("1e-400"), 0.0);     // underflow rounds to the nearest double
  EXPECT_EQ(parse_finite("5e-321"), 5e-321);  // a subnormal reads as itself
  EXPECT_FALSE(parse_finite("+-5"));
  EXPECT_FALSE(parse_finite("++5"));
  EXPECT_FALSE(parse_finite("1e400"));
  EXPECT_FALSE(parse_finite("nan"));
  EXPECT_FALSE(parse_finite("inf"));
  EXPECT_FALSE(parse_finite("0x10"));
  EXPECT_FALSE(parse_finite("1.5 "));
  EXPECT_FALSE(parse_finite(""));
  EXPECT_EQ(clipped(std::string(100, 'a')).size(), 43u);
  EXPECT_EQ(without_bom("\xef\xbb\xbft,gx"), "t,gx");
}

}  // namespace
}  // namespace gyrocal
