// A table of text cells, laid out for a terminal (columns padded to their widest cell, right-
// aligned unless marked left, two spaces before the first and one between columns) or as a
// Markdown table, from the same cells. The report stage's tables and the paper's reproduction are
// built as these; other printed tables still lay out their own columns.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace gyrocal {

struct TextTable {
  std::vector<std::string> head = {};
  std::vector<std::vector<std::string>> rows = {};  // each as long as head
  std::vector<std::size_t> min_width = {};          // per column (missing entries: 0)
  std::vector<bool> left = {};                      // per column: left-aligned (missing entries: right)

  std::string text() const;
  std::string markdown() const;
};

}  // namespace gyrocal
