// SPDX-License-Identifier: Apache-2.0
// Every public header of the core, compiled as a user who includes them with -I compiles them
// (CTest core.headers_warnings: -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Werror,
// Takens' headers on -I, not -isystem). Warnings of a template appear only where it is
// instantiated, so the main templates are instantiated here for float and for double: the
// streaming cores explicitly (every member), the batch functions by calls in a function
// template instantiated for both. Compiling this file is the check; nothing runs.
#include "takens/adaptive_rules.hpp"
#include "takens/batch/adaptive_dmdd.hpp"
#include "takens/batch/baselines.hpp"
#include "takens/batch/delay_embedding.hpp"
#include "takens/batch/dmd.hpp"
#include "takens/batch/dmd_operator.hpp"
#include "takens/batch/dmd_snapshots.hpp"
#include "takens/batch/robust_dmdd.hpp"
#include "takens/defaults.hpp"
#include "takens/prior.hpp"
#include "takens/sized.hpp"
#include "takens/small_cholesky.hpp"
#include "takens/small_complex.hpp"
#include "takens/status.hpp"
#include "takens/stream/adaptive_anticipator.hpp"
#include "takens/stream/anticipator.hpp"
#include "takens/stream/ar_model.hpp"
#include "takens/stream/delay_gram.hpp"
#include "takens/stream/forecaster.hpp"
#include "takens/stream/gated_anticipator.hpp"
#include "takens/stream/guards.hpp"
#include "takens/stream/robust_anticipator.hpp"

#include <span>

// The streaming cores at the firmware's and the host's sizes, each member instantiated.
template class takens::Anticipator<float, 15, 100, 20, 20, 3>;
template class takens::Anticipator<double, 15, 100, 20, 20, 3>;
template class takens::Anticipator<float, 15, 100, 20, 20, 3, float>;
template class takens::RobustAnticipator<float, 15, 100, 30, 20>;
template class takens::RobustAnticipator<double, 15, 100, 30, 20>;
template class takens::AdaptiveAnticipator<float, 15, 100, 30, 20>;
template class takens::AdaptiveAnticipator<double, 15, 100, 30, 20>;
template class takens::AdaptiveAnticipator<float, 15, 100, 30, 20, 15, float>;
template class takens::GatedAnticipator<float, 15, 100, 30, 20>;
template class takens::GatedAnticipator<double, 15, 100, 30, 20>;
template class takens::detail::DelayGram<float, double, 15, 100, 30>;
template class takens::detail::DelayGram<double, double, 15, 100, 30, 3>;
template class takens::detail::ArModel<float, double, 8>;
template class takens::detail::ArModel<double, double, 8>;
template class takens::detail::ArClamp<double, 8>;
template class takens::detail::ArClamp<float, 8>;
template class takens::CoreForecaster<takens::Anticipator<double, 15, 100, 20, 20, 3>>;
template class takens::CoreForecaster<takens::AdaptiveAnticipator<double, 15, 100, 30, 20>>;
template class takens::detail::Sized<takens::Anticipator<float, 15, 100, 20, 20, 3>, 15, 100, 80,
                                     20, 3>;
template class takens::detail::Sized<takens::AdaptiveAnticipator<double, 15, 100, 21, 20>, 15, 100,
                                     80, 20, 15>;

namespace {

template <typename Scalar>
int use_batch_and_helpers() {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const Matrix window = Matrix::Random(6, 100);
  Matrix out;
  int bad = 0;
  takens::DmdModel<Scalar> model;
  takens::DmdSettings<Scalar> dmd;
  bad += takens::fit_dmd(window, 80, dmd, model) != takens::Status::kOk;
  bad += takens::fit_dmd_snapshots(window, 80, dmd, model) != takens::Status::kOk;
  out = takens::forecast(model, 10);
  out = takens::reconstruct(model);
  takens::RobustDmddSettings<Scalar> robust;
  takens::RobustDmddInfo robust_info;
  bad += takens::forecast_robust_dmdd(window, 10, robust, out, &robust_info) != takens::Status::kOk;
  bad += takens::robust_dmdd_filter(window, 10, robust, out) != takens::Status::kOk;
  takens::AdaptiveDmddSettings<Scalar> adaptive;
  takens::AdaptiveDmddInfo adaptive_info;
  bad += takens::forecast_adaptive_dmdd(window, 10, adaptive, out, &adaptive_info) !=
         takens::Status::kOk;
  out = takens::forecast_zero_order_hold(window, 10);
  out = takens::forecast_constant_velocity(window, 10);
  Matrix band, gram;
  takens::delay_gram(window, 80, band, gram);
  out = takens::delay_gram(window, 80);
  takens::delay_embed(window, 80, out);
  takens::DmdOperator<Scalar> op;
  (void)op;

  Scalar values[16] = {};
  Scalar lo = 0, hi = 0;
  takens::trimmed_range(values, 16, Scalar(0), lo, hi);
  takens::sorted_range(values, 16, Scalar(0), lo, hi);
  bad += !takens::detail::finite_frame(values, 16);
  bad += takens::detail::plausible(values, 2, 3, 0, Scalar(0), Scalar(1), Scalar(1000));

  // The prior: features of a two-frame window, then its forecast.
  takens::PriorView<Scalar> prior;
  prior.channels = 2;
  prior.window = 2;
  prior.horizon = 1;
  const Scalar zero[4] = {};
  prior.feature_mean = prior.target_mean = prior.weights = zero;
  Scalar phi[2] = {};
  takens::prior_features(
      prior, [&](int k) { return values + 2 * k; }, phi);
  Scalar forecast[2] = {};
  bad += takens::prior_forecast<Scalar>(prior, std::span<const Scalar>(phi, 2),
                                        std::span<const Scalar>(values, 2), 1,
                                        std::span<Scalar>(forecast, 2)) != takens::Status::kOk;

  takens::SmallComplex<Scalar> c{Scalar(1), Scalar(2)};
  c = c * c + c;
  bad += c.re > Scalar(0);
  return bad;
}

}  // namespace

int headers_check_uses() {
  return use_batch_and_helpers<float>() + use_batch_and_helpers<double>();
}
