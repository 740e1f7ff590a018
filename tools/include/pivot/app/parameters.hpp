#pragma once
// Adapter: the interpreter's ParameterAccess over a params::Store, so that
// G10 L52 writes go through the store's lock and audit log and the P1970x
// belief follows the page.

#include <string>

#include "pivot/interp/parameters.hpp"
#include "pivot/params/store.hpp"

namespace pivot::app {

class StoreParameters : public interp::ParameterAccess {
 public:
  StoreParameters(params::Store& store, const kin::MachineModel& nominal, std::string time)
      : store_(store), nominal_(nominal), time_(std::move(time)), model_(params::p1970x_model(store, nominal)) {}

  double value(int number) const override { return store_.value(number); }
  bool bit(int number, int bit) const override { return store_.bit(number, bit); }
  std::string write(int number, double value, int bit, const std::string& source) override {
    // An NC program writes as a program: never PWE, protected parameters only
    // while an operator has PWE on.
    params::WriteStatus st = store_.set(number, value, params::Source{source, time_, params::Origin::Program}, bit);
    if (st != params::WriteStatus::Ok) return params::Store::explain(st, number);
    model_ = params::p1970x_model(store_, nominal_);
    return {};
  }
  const kin::MachineModel& p1970x_model() const override { return model_; }

 private:
  params::Store& store_;
  const kin::MachineModel& nominal_;
  std::string time_;
  kin::MachineModel model_;
};

}  // namespace pivot::app
