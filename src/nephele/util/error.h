// error.h: the one exception type the library throws for bad input and failed I/O.
#pragma once

#include <stdexcept>
#include <string>

namespace nephele {

// Bad input or a failed operation. The message names the file (or flag) and the problem;
// library code throws it and never exits; only main() catches it.
class Error final : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// A request that contradicts itself or the files it names (flags that do not go together, an
// output that is one of the inputs): the CLI's exit status 2, Python's ValueError.
class UsageError final : public std::runtime_error {
public:
    explicit UsageError(const std::string& message) : std::runtime_error(message) {}
};

// An Error whose message is "FILE: PROBLEM".
Error fileError(const std::string& path, const std::string& problem);

}  // namespace nephele
