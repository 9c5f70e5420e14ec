// SPDX-License-Identifier: Apache-2.0
// Forecaster: any streaming core (anticipator.hpp, robust_anticipator.hpp,
// adaptive_anticipator.hpp) behind one virtual interface, for code that picks the method at run
// time (the host tools' --method). Capacity-free: the sizes are the core's, fixed at compile time.
//
// CoreForecaster<Core> holds its core by value: no allocation, no exception, the core's memory
// only (it can live in static storage on a microcontroller). A virtual call per frame costs
// nothing next to the model's work. Cores are picked by their Settings (core headers); building
// one from a method name is the host's (app/forecaster.hpp: make_forecaster).
#pragma once

#include "takens/status.hpp"

#include <cstdint>

namespace takens {

class Forecaster {
 public:
  virtual ~Forecaster() = default;
  // The newest frame (the core's `channels` values): the core's Status (kNotReady while fewer
  // than `context` frames are held).
  virtual Status push(const double* frame) = 0;
  // out: targets x h, column-major, as the cores write it.
  virtual Status forecast(int h, double* out) = 0;
  virtual void reset() = 0;
  virtual int max_horizon() const = 0;
  virtual std::uint64_t refits() const = 0;  // models fitted since the last reset
};

template <typename Core>
class CoreForecaster final : public Forecaster {
 public:
  Status configure(const typename Core::Settings& s) { return core_.configure(s); }
  Status push(const double* frame) override { return core_.push(frame); }
  Status forecast(int h, double* out) override { return core_.forecast(h, out); }
  void reset() override { core_.reset(); }
  int max_horizon() const override { return Core::max_horizon; }
  std::uint64_t refits() const override { return core_.stats().refits; }
  const Core& core() const { return core_; }

 private:
  Core core_;
};

}  // namespace takens
