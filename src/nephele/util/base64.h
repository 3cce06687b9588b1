// base64.h: RFC 4648 base64 (standard alphabet, '=' padding), for the binary arrays a model
// file carries inside its JSON (the detail field of model version 2). Written here because no
// library the project already links offers it as a public API (nlohmann::json has none;
// OpenSSL and Boost.Beast's would add a dependency or a detail namespace for 40 lines).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace nephele {

std::string base64Encode(std::span<const uint8_t> bytes);
// The bytes, or nothing when text is not base64 (a character outside the alphabet, a length
// that is not a multiple of 4, padding anywhere but at the end). No whitespace is accepted.
std::optional<std::vector<uint8_t>> base64Decode(std::string_view text);

}  // namespace nephele
