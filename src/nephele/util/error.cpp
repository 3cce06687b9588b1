#include "nephele/util/error.h"

namespace nephele {

Error fileError(const std::string& path, const std::string& problem) { return Error(path + ": " + problem); }

}  // namespace nephele
