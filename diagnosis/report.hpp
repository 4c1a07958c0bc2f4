#pragma once
// What a diagnosis writes, from its typed result: diagnosis.json (to_json) and report.md, what a user
// reads first (verdict, where, which effect, how much closer on held-out conditions), with the figures
// tools/plot_diagnosis.py draws next to it.
#include <nlohmann/json.hpp>
#include <string>

#include "diagnosis/diagnose.hpp"

namespace molesim::diagnosis {
// diagnosis.json without what only the command knows (data, model, wall_s)
nlohmann::json to_json(const Diagnosis& d);
std::string report_markdown(const Diagnosis& d, const std::string& data_origin, const std::string& model_origin);
std::string selfcheck_markdown(const nlohmann::json& selfcheck);
}  // namespace molesim::diagnosis
