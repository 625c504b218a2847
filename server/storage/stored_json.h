#pragma once
// How JSON columns (scenarios, manifests, channel layouts, metrics, batch and tuning specs) are
// written to and read from the store, for server/storage/store.cc and research_store.cc alike.

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace wmrlab {

// Invalid UTF-8 (user strings) is replaced, never thrown on; NaN and ±Inf (a diverged run's
// metrics) are stored as the strings "NaN" / "Infinity" / "-Infinity" that the API hands out,
// so what is read back still says which value was not finite (null would read as "absent").
std::string DumpForStorage(const nlohmann::json& value);

// null for a NULL or empty column. Stored by DumpForStorage, so a parse failure means a
// corrupted row: reported as null (discarded) rather than failing the whole request.
nlohmann::json ParseStored(const std::optional<std::string>& text);

}  // namespace wmrlab
