#include "gyrocal/paper/reproduce.hpp"

#include <chrono>
#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"

#include "common.hpp"

namespace gyrocal::cli {

void add_reproduce(CLI::App& app) {
  struct Flags {
    std::string out, tables;
    std::uint64_t seed = 1;
    int seeds = 25;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "reproduce",
      "The source paper recomputed from its published tables: Table 1's line against the published K, "
      "Tables 3 and 4 recomputed, the network retrained over many seeds, the inconsistencies");
  cmd->add_option("--out", f->out, "Folder for the Markdown report and its plots (none: terminal only)");
  cmd->add_option("--seed", f->seed, "First network seed, and the simulation's seed")
      ->default_val(1)
      ->check(whole_number());
  cmd->add_option("--seeds", f->seeds, "Networks trained on Table 1 (at least 20 for a fair median)")->default_val(25);
  cmd->add_option("--tables", f->tables, "Folder with the paper's CSV tables (default: the built-in transcription)");
  cmd->callback([f] {
    ReproduceOptions o;
    o.seed = f->seed;
    o.seeds = f->seeds;
    o.validate();  // before the tables are read
    const auto start = std::chrono::steady_clock::now();
    const PaperTables tables = f->tables.empty() ? paper_tables() : read_paper_tables(f->tables);
    const Reproduction r = reproduce(tables, o);
    fmt::print(summary(), "{}", reproduction_text(r));
    if (!f->out.empty()) {
      namespace fs = std::filesystem;
      make_output_folder(f->out);
      const std::string base = (fs::path(f->out) / "reproduce").string();
      const std::string note = write_reproduction_plots(r, base);
      if (!note.empty()) warn(note);
      write_text_file((fs::path(f->out) / "REPORT.md").string(),
                      reproduction_markdown(r, note.empty() ? "reproduce-table1.png" : "",
                                            note.empty() ? "reproduce-errors.png" : ""));
      fmt::print(summary(), "\nreport: {}/REPORT.md\n", f->out);
    }
    info(fmt::format("reproduce: {:.2f} s",
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
  });
}

}  // namespace gyrocal::cli
