#pragma once
// Text helpers for messages (private to the library and its front ends).
#include <cstddef>
#include <string>
#include <string_view>

namespace cotrans {

/// `text` as it may be echoed in a message: whole up to `limit` characters, else its first
/// ~limit bytes (never cutting a UTF-8 sequence) followed by "... (N characters)", so a
/// 10 MB value gives a one-line message.
inline std::string clip_echo(std::string_view text, std::size_t limit = 80) {
  if (text.size() <= limit) return std::string(text);
  std::size_t cut = limit - 3;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
  return std::string(text.substr(0, cut)) + "... (" + std::to_string(text.size()) + " bytes)";
}

}  // namespace cotrans
