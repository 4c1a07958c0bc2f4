#pragma once
// report.md of a diagnosis: what a user reads first (verdict, where, which effect, how much closer
// on held-out conditions), with the figures tools/plot.py draws next to it.
#include <nlohmann/json.hpp>
#include <string>

namespace molesim::diagnosis {
std::string report_markdown(const nlohmann::json& diagnosis, const std::string& data_origin, const std::string& model_origin);
std::string selfcheck_markdown(const nlohmann::json& selfcheck);
}  // namespace molesim::diagnosis
