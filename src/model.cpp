#include "gyrocal/model.hpp"

#include "gyrocal/error.hpp"
#include "gyrocal/linear_model.hpp"
#include "gyrocal/linear_variants.hpp"
#include "gyrocal/nn_model.hpp"
#include "gyrocal/table_model.hpp"

namespace gyrocal {

unsigned Model::blind_axes(const Eigen::Vector3d&) const { return 0; }

void Model::rate_dps_batch_flagged(const double* const in[3], double* const out[3], unsigned* blind,
                                   std::size_t n) const {
  for (std::size_t r = 0; r < n; ++r) blind[r] = blind_axes({in[0][r], in[1][r], in[2][r]});
  rate_dps_batch(in, out, n);
}

void Model::rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n) const {
  for (std::size_t r = 0; r < n; ++r) {
    const Eigen::Vector3d w = rate_dps(Eigen::Vector3d(in[0][r], in[1][r], in[2][r]));
    out[0][r] = w[0];
    out[1][r] = w[1];
    out[2][r] = w[2];
  }
}

const std::vector<ModelType>& model_types() {
  static const std::vector<ModelType> types = {linear_model_type(), linear_asym_model_type(), poly_model_type(),
                                               table_model_type(), nn_model_type()};
  return types;
}

void require_no_settings(const Json& settings, const std::string& model) {
  if (!settings.is_null() && !(settings.is_object() && settings.empty()))
    throw_usage("the " + model + " model takes no settings");
}

const ModelType& find_model_type(const std::string& name) {
  std::string known;
  for (const ModelType& t : model_types()) {
    if (t.name == name) return t;
    known += (known.empty() ? "" : ", ") + t.name;
  }
  throw_usage("unknown model '" + name + "': expected one of " + known);
}

std::unique_ptr<Model> model_from_json(const Json& doc, const std::string& source) {
  check_format(doc, "model", 1, source);
  const JsonObject o(doc, source);
  const std::string type = o.string("type");
  for (const ModelType& t : model_types())
    if (t.name == type) return t.read(doc, source);
  std::string known;
  for (const ModelType& t : model_types()) known += (known.empty() ? "" : ", ") + t.name;
  throw_at(source, 0, "\"type\": unknown model type '" + type + "', expected one of " + known);
}

std::unique_ptr<Model> load_model(const std::string& path) { return model_from_json(read_json_file(path), path); }

void save_model(const std::string& path, const Model& model) { write_json_file(path, model.to_json()); }

}  // namespace gyrocal
