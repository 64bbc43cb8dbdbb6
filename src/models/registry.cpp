// The registry of model types: the one place that knows every concrete model. A new model adds
// its ModelType here; nothing else in the library lists the models.
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/models/asymmetric.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/models/polynomial.hpp"
#include "gyrocal/models/table.hpp"
#include "gyrocal/models/thermal.hpp"

namespace gyrocal {

const std::vector<ModelType>& model_types() {
  static const std::vector<ModelType> types = {linear_model_type(), linear_asym_model_type(), poly_model_type(),
                                               table_model_type(), nn_model_type()};
  return types;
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
  // A thermal model is fitted from a thermal session (fit --thermal), not from plateau means, so it
  // is read here and is not among the types fitted by name.
  if (type == ThermalModel::kType) return with_json_errors(source, [&] { return ThermalModel::read(doc, source); });
  for (const ModelType& t : model_types())
    if (t.name == type) return with_json_errors(source, [&] { return t.read(doc, source); });
  std::string known;
  for (const ModelType& t : model_types()) known += (known.empty() ? "" : ", ") + t.name;
  known += std::string(", ") + ThermalModel::kType;
  throw_at(source, 0, "\"type\": unknown model type '" + type + "', expected one of " + known);
}

std::unique_ptr<Model> load_model(const std::string& path) { return model_from_json(read_json_file(path), path); }

void save_model(const std::string& path, const Model& model) {
  const Json doc = model.to_json();
  model_from_json(doc, path);  // what cannot be read back is not written
  write_json_file(path, doc);
}

}  // namespace gyrocal
