// The JSON types by name only, for headers that pass them through without looking inside:
// nlohmann's forward declarations instead of its whole header. Sources that build or read JSON
// include gyrocal/core/json.hpp.
#pragma once

#include <nlohmann/json_fwd.hpp>

namespace gyrocal {

using Json = nlohmann::json;
class JsonObject;

}  // namespace gyrocal
