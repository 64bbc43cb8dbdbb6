// Names of an enum's values, in one table: the name each value is written as, the aliases it is
// also read from, and the message for a name that is none of them. Every enum that appears in a
// file or on the command line goes through one of these, so that writing and reading agree.
//
//   inline constexpr EnumTable<Frame, 6> kFrames{"frame", {{{Frame::outer, "outer"}, ...,
//                                                          {Frame::outer, "x"}, ...}}};
//   kFrames.name(Frame::inner) == "inner";  kFrames.parse("x") == Frame::outer;
//   kFrames.parse("q") throws the usage Error "unknown frame 'q': expected outer, middle or inner"
#pragma once

#include <algorithm>
#include <array>
#include <cctype>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "gyrocal/core/error.hpp"

namespace gyrocal {

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

// The first entry of each value is its name; later entries of the same value are aliases, read but
// never written and not listed in the message.
template <class E, std::size_t N>
struct EnumTable {
  std::string_view what;  // what a value is, for messages: "frame", "trainer"
  std::array<EnumName<E>, N> entries;
  bool ignore_case = false;

  constexpr std::string_view name(E value) const {
    for (const EnumName<E>& e : entries)
      if (e.value == value) return e.name;
    return "?";
  }
  std::optional<E> find(std::string_view text) const {
    for (const EnumName<E>& e : entries)
      if (same(e.name, text)) return e.value;
    return std::nullopt;
  }
  // The value named text; otherwise a usage Error naming what was expected.
  E parse(std::string_view text) const {
    if (const std::optional<E> v = find(text)) return *v;
    throw_usage("unknown " + std::string(what) + " '" + std::string(text) + "': expected " + expected());
  }
  // "a, b or c": the names, aliases left out.
  std::string expected() const {
    std::string out;
    std::size_t listed = 0, count = 0;
    for (std::size_t i = 0; i < N; ++i) count += canonical(i);
    for (std::size_t i = 0; i < N; ++i) {
      if (!canonical(i)) continue;
      if (listed > 0) out += listed + 1 == count ? " or " : ", ";
      out += entries[i].name;
      ++listed;
    }
    return out;
  }

 private:
  constexpr bool canonical(std::size_t i) const {
    for (std::size_t k = 0; k < i; ++k)
      if (entries[k].value == entries[i].value) return false;
    return true;
  }
  bool same(std::string_view a, std::string_view b) const {
    if (!ignore_case) return a == b;
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
             return std::toupper(static_cast<unsigned char>(x)) == std::toupper(static_cast<unsigned char>(y));
           });
  }
};

}  // namespace gyrocal
