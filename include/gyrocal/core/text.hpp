// Small text helpers shared by the readers of lists on the command line and in files.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gyrocal {

// The items of a separated list ("outer, middle" -> "outer", "middle"), each with the blanks
// (spaces and tabs) around it removed; an empty text gives no items, an empty item stays ("").
std::vector<std::string> split_list(std::string_view text, char separator = ',');

// The one number syntax of gyrocal's text files and flags: an optional sign ('+' or '-'), then a
// decimal number as std::from_chars reads it (digits, a point, an exponent), and nothing else.
// A value too small for a double reads as the nearest one (0 or a subnormal), as every decimal is
// rounded; a value too large, nan and inf give nullopt, as does anything else ("+-5", "0x10").
std::optional<double> parse_finite(std::string_view text);

// text with every byte that could act on a terminal or start a line written as an escape: the
// control characters (\n, \r, \t, and \xHH for the others and DEL), the C1 controls U+0080 to
// U+009F, and bytes that are not UTF-8 (\xHH). Names from files (topics, columns, a model's file
// name) go through it before they reach a message, a comment line or a parameter file. With
// keep_newlines, '\n' stays: for a whole message of several lines on its way to the terminal.
std::string printable(std::string_view text, bool keep_newlines = false);

// The prefix of text of at most max_bytes, with "..." when cut, and printable: for quoting input in
// messages.
std::string clipped(std::string_view text, std::size_t max_bytes = 40);

// text without a UTF-8 byte order mark at its start.
std::string_view without_bom(std::string_view text);

}  // namespace gyrocal
