#pragma once
// Small checks shared by the parsers of request documents (batches, tunings): unknown keys and
// non-negative integers, each problem recorded with its JSON Pointer.

#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

// Records "<at>/<key>: is not a known field (known: ...)" for every key of `object` not in `known`.
void RequireKnownFields(const nlohmann::json& object, const std::string& at, std::initializer_list<const char*> known,
                        ValidationIssues& issues);

// A batch's or tuning's name: a string of 1..max_length bytes without control characters (a
// name ends up in CSV rows, logs and file names, where CR/LF would start a forged line).
// Records the problem at `at` and returns false otherwise.
bool CheckName(const nlohmann::json& value, const std::string& at, std::size_t max_length, ValidationIssues& issues);

// 7 written in C++ is a signed JSON integer, "7" parsed from text an unsigned one: both count.
bool IsNonNegativeInteger(const nlohmann::json& value);

}  // namespace wmrlab
