#pragma once
// Names read from a dump (groups, tasks, attributes) may hold any byte. Messages are one line and
// tables one line per row, so every name is shown through printable(): C-style escapes for the
// bytes a terminal would act on, the rest as is. CSV, JSON and HDF5 outputs keep the exact bytes
// (their writers quote or escape by their own rules).
#include <string>
#include <string_view>

namespace wam::io {

// \n \r \t and \xNN for the other control bytes (C0 and DEL) and for bytes that are not valid
// UTF-8; \u0085 style for the C1 controls and U+2028 / U+2029 (line breaks to some terminals).
// A backslash is kept as it is, so printable(printable(s)) == printable(s): a message may pass
// through it at every layer without being escaped twice.
std::string printable(std::string_view text);

// A word for a POSIX shell, for the commands the tool prints or runs: as it is when it holds only
// the characters of a plain path (letters, digits, _-+./,:=), else single-quoted ('\'' for a quote).
std::string shell_word(const std::string& word);

// The length of the valid UTF-8 sequence starting at text[i], or 0 if none starts there.
std::size_t utf8_sequence_length(std::string_view text, std::size_t i);

}  // namespace wam::io
