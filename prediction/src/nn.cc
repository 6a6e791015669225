#include "mpdm/prediction/nn.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm::nn {

namespace {

// A view of `rows` rows of `cols` coefficients starting at `data`, consecutive rows `stride`
// coefficients apart: one time step of a (batch * steps) x cols vehicle-major matrix.
template <typename T>
using Strided = Eigen::Map<Matrix<T>, 0, Eigen::OuterStride<>>;
template <typename T>
using ConstStrided = Eigen::Map<const Matrix<T>, 0, Eigen::OuterStride<>>;

std::string Shape(Eigen::Index rows, Eigen::Index cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

// Every row of m = the row vector b. Row by row: Eigen's rowwise() broadcast on a row-major
// matrix compiles to scalar code, and a product accumulated onto the bias (noalias() +=) skips
// the zero fill of a plain product assignment.
template <typename Derived, typename Vector>
void FillRows(Eigen::MatrixBase<Derived>& m, const Vector& b) {
  for (Eigen::Index i = 0; i < m.rows(); ++i) m.row(i) = b;
}

void CheckSequence(const std::string& name, Eigen::Index cols, int steps, int input_size) {
  MPDM_CHECK_ARGUMENT(steps >= 1, name, "needs at least one step");
  MPDM_CHECK_ARGUMENT(cols == static_cast<Eigen::Index>(steps) * input_size, name,
                      "input has " + std::to_string(cols) + " columns, expected " +
                          std::to_string(steps) + " steps x " + std::to_string(input_size));
}

template <typename T>
void CheckStateGradients(const std::string& name, const ConstRef<T>& dh_last,
                         const Matrix<T>* dh_all, int batch, int steps, int hidden) {
  MPDM_CHECK_ARGUMENT(dh_last.rows() == batch && dh_last.cols() == hidden, name,
                      "state gradient is " + Shape(dh_last.rows(), dh_last.cols()) + ", expected " +
                          Shape(batch, hidden));
  MPDM_CHECK_ARGUMENT(dh_all == nullptr || (dh_all->rows() == batch &&
                                            dh_all->cols() == Eigen::Index{steps} * hidden),
                      name, "all-states gradient has the wrong shape");
}

}  // namespace

void ThrowLayoutMismatch(std::string_view operation) {
  ThrowInvalidArgument(std::string("ParameterSet::") + std::string(operation),
                       "the parameter sets differ in names or shapes");
}

double UniformDraw(std::mt19937_64& rng, double lo, double hi) {
  const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  return lo + (hi - lo) * u;
}

// ---------------------------------------------------------------------------------------------
// ParameterSet

template <typename T>
Parameter<T>& ParameterSet<T>::Add(std::string name, int rows, int cols) {
  CheckArgument(!name.empty(), "name", "must not be empty");
  MPDM_CHECK_ARGUMENT(Find(name) == nullptr, "name", "'" + name + "' is already registered");
  MPDM_CHECK_ARGUMENT(rows >= 0 && cols >= 0, name, "negative size " + Shape(rows, cols));
  auto p = std::make_unique<Parameter<T>>();
  p->name = std::move(name);
  p->value = Matrix<T>::Zero(rows, cols);
  p->grad = Matrix<T>::Zero(rows, cols);
  params_.push_back(std::move(p));
  return *params_.back();
}

template <typename T>
Parameter<T>* ParameterSet<T>::Find(std::string_view name) {
  for (auto& p : params_)
    if (p->name == name) return p.get();
  return nullptr;
}

template <typename T>
const Parameter<T>* ParameterSet<T>::Find(std::string_view name) const {
  for (const auto& p : params_)
    if (p->name == name) return p.get();
  return nullptr;
}

template <typename T>
std::int64_t ParameterSet<T>::NumScalars() const {
  std::int64_t n = 0;
  for (const auto& p : params_) n += p->value.size();
  return n;
}

template <typename T>
void ParameterSet<T>::ZeroGrad() {
  for (auto& p : params_) p->grad.setZero();
}

template <typename T>
void ParameterSet<T>::AddGradientsFrom(const ParameterSet& other) {
  if (!SameLayout(other)) ThrowLayoutMismatch("AddGradientsFrom");
  for (int i = 0; i < size(); ++i) params_[i]->grad += other[i].grad;
}

template <typename T>
void ParameterSet<T>::ScaleGradients(T factor) {
  for (auto& p : params_) p->grad *= factor;
}

template <typename T>
double ParameterSet<T>::GradientNorm() const {
  double sum = 0;
  for (const auto& p : params_) sum += p->grad.template cast<double>().squaredNorm();
  return std::sqrt(sum);
}

// ---------------------------------------------------------------------------------------------
// Linear

template <typename T>
Linear<T>::Linear(ParameterSet<T>& params, const std::string& name, int in, int out, Init init,
                  std::mt19937_64& rng)
    : in_(in), out_(out) {
  MPDM_CHECK_ARGUMENT(in > 0 && out > 0, name, "sizes must be positive, got " + Shape(out, in));
  w_ = &params.Add(name + ".weight", out, in);
  b_ = &params.Add(name + ".bias", 1, out);
  const double bound = init == Init::kHe ? std::sqrt(6.0 / in) : std::sqrt(6.0 / (in + out));
  for (int i = 0; i < out; ++i)
    for (int j = 0; j < in; ++j) w_->value(i, j) = static_cast<T>(UniformDraw(rng, -bound, bound));
}

template <typename T>
void Linear<T>::Forward(const ConstRef<T>& x, Matrix<T>& y) {
  MPDM_CHECK_ARGUMENT(
      x.cols() == in_, w_->name,
      "input has " + std::to_string(x.cols()) + " columns, expected " + std::to_string(in_));
  if (training_) x_ = x;
  y.resize(x.rows(), out_);
  FillRows(y, b_->value.row(0));
  y.noalias() += x * w_->value.transpose();
}

template <typename T>
void Linear<T>::Backward(const ConstRef<T>& dy, Matrix<T>* dx) {
  if (!training_) throw std::logic_error(w_->name + ": Backward in inference mode");
  MPDM_CHECK_ARGUMENT(
      dy.rows() == x_.rows() && dy.cols() == out_, w_->name,
      "output gradient is " + Shape(dy.rows(), dy.cols()) + ", expected " + Shape(x_.rows(), out_));
  w_->grad.noalias() += dy.transpose() * x_;
  b_->grad.row(0) += dy.colwise().sum();
  if (dx != nullptr) {
    dx->resize(dy.rows(), in_);
    dx->noalias() = dy * w_->value;
  }
}

// ---------------------------------------------------------------------------------------------
// Relu

template <typename T>
void Relu<T>::Forward(const ConstRef<T>& x, Matrix<T>& y) {
  if (y.data() != x.data()) y.resize(x.rows(), x.cols());
  y = x.cwiseMax(T(0));
  if (training_) y_ = y;
}

template <typename T>
void Relu<T>::Backward(const ConstRef<T>& dy, Matrix<T>& dx) {
  if (!training_) throw std::logic_error("Relu: Backward in inference mode");
  MPDM_CHECK_ARGUMENT(dy.rows() == y_.rows() && dy.cols() == y_.cols(), "Relu",
                      "output gradient is " + Shape(dy.rows(), dy.cols()) + ", expected " +
                          Shape(y_.rows(), y_.cols()));
  if (dx.data() != dy.data()) dx.resize(dy.rows(), dy.cols());
  dx = (y_.array() > T(0)).select(dy.array(), T(0)).matrix();
}

// ---------------------------------------------------------------------------------------------
// RecurrentLayer

template <typename T>
RecurrentLayer<T>::RecurrentLayer(ParameterSet<T>& params, const std::string& name, int gates,
                                  int input_size, int hidden_size, std::mt19937_64& rng)
    : in_(input_size), hidden_(hidden_size) {
  MPDM_CHECK_ARGUMENT(input_size > 0 && hidden_size > 0, name,
                      "sizes must be positive, got input " + std::to_string(input_size) +
                          ", hidden " + std::to_string(hidden_size));
  const int g = gates * hidden_size;
  w_ih_ = &params.Add(name + ".weight_ih", g, input_size);
  w_hh_ = &params.Add(name + ".weight_hh", g, hidden_size);
  b_ih_ = &params.Add(name + ".bias_ih", 1, g);
  b_hh_ = &params.Add(name + ".bias_hh", 1, g);
  const double k = 1.0 / std::sqrt(static_cast<double>(hidden_size));
  for (Parameter<T>* p : {w_ih_, w_hh_, b_ih_, b_hh_})
    for (Eigen::Index i = 0; i < p->value.size(); ++i)
      p->value.data()[i] = static_cast<T>(UniformDraw(rng, -k, k));
}

template <typename T>
void RecurrentLayer<T>::BeginForward(const ConstRef<T>& x, int steps, const ConstRef<T>& bias,
                                     Matrix<T>* h_all) {
  CheckSequence(w_ih_->name, x.cols(), steps, in_);
  batch_ = static_cast<int>(x.rows());
  steps_ = steps;
  // All steps' input projections in one product: the frame-major batch x (steps * in) matrix is
  // the (batch * steps) x in matrix of single frames.
  const T* xdata = x.data();
  if (training_ || x.outerStride() != x.cols()) {
    x_ = x;
    xdata = x_.data();
  }
  const Eigen::Map<const Matrix<T>> frames(xdata, Eigen::Index{batch_} * steps, in_);
  gi_.resize(frames.rows(), bias.cols());
  FillRows(gi_, bias.row(0));
  gi_.noalias() += frames * w_ih_->value.transpose();
  h_.setZero(batch_, hidden_);
  if (training_) hprev_.resize(frames.rows(), hidden_);
  if (h_all != nullptr) h_all->resize(batch_, Eigen::Index{steps} * hidden_);
}

template <typename T>
void RecurrentLayer<T>::CheckBackward(const ConstRef<T>& dh_last, const Matrix<T>* dh_all) const {
  if (!training_) throw std::logic_error(w_ih_->name + ": Backward in inference mode");
  MPDM_CHECK_ARGUMENT(steps_ > 0, w_ih_->name, "Backward before Forward");
  CheckStateGradients(w_ih_->name, dh_last, dh_all, batch_, steps_, hidden_);
}

template <typename T>
void RecurrentLayer<T>::EndBackward(const Matrix<T>& dgh, Matrix<T>* dx) {
  const Matrix<T>& dgi = gi_;
  // b_hh is added where W_hh h is (the GRU's b_hn inside r's product too): dgh is its gradient.
  b_hh_->grad.row(0) += dgh.colwise().sum();
  // Step 0 starts from h_0 = 0: it adds nothing to weight_hh's gradient.
  if (steps_ > 1) {
    const Eigen::Index later = Eigen::Index{steps_ - 1} * batch_;
    w_hh_->grad.noalias() += dgh.bottomRows(later).transpose() * hprev_.bottomRows(later);
  }
  const Eigen::Index rows = Eigen::Index{batch_} * steps_;
  const Eigen::Map<const Matrix<T>> frames(x_.data(), rows, in_);
  w_ih_->grad.noalias() += dgi.transpose() * frames;
  b_ih_->grad.row(0) += dgi.colwise().sum();
  if (dx != nullptr) {
    dx->resize(batch_, Eigen::Index{steps_} * in_);
    Eigen::Map<Matrix<T>> dframes(dx->data(), rows, in_);
    dframes.noalias() = dgi * w_ih_->value;
  }
  steps_ = 0;  // gi_ now holds gradients: a second Backward needs a new Forward
}

// ---------------------------------------------------------------------------------------------
// Gru

template <typename T>
void Gru<T>::Forward(const ConstRef<T>& x, int steps, Matrix<T>& h_last, Matrix<T>* h_all) {
  const int hs = hidden_, g = 3 * hidden_;
  // The hidden biases of r and z are constant terms of the same sums: folded in here once.
  // That of n is multiplied by r and stays in the per-step product.
  bias_.resize(1, g);
  bias_.row(0) = b_ih_->value.row(0);
  bias_.leftCols(2 * hs) += b_hh_->value.leftCols(2 * hs);
  this->BeginForward(x, steps, bias_, h_all);
  bias_.leftCols(2 * hs).setZero();
  bias_.rightCols(hs) = b_hh_->value.rightCols(hs);  // now the per-step bias [0, 0, b_hn]
  const int batch = batch_;

  gh_.resize(batch, g);
  const Eigen::Index cache_rows = training_ ? Eigen::Index{batch} * steps : batch;
  r_.resize(cache_rows, hs);
  z_.resize(cache_rows, hs);
  n_.resize(cache_rows, hs);
  if (training_) ghn_.resize(cache_rows, hs);

  for (int t = 0; t < steps; ++t) {
    const ConstStrided<T> gi(gi_.data() + Eigen::Index{t} * g, batch, g,
                             Eigen::OuterStride<>(Eigen::Index{steps} * g));
    FillRows(gh_, bias_.row(0));
    if (t > 0) gh_.noalias() += h_ * w_hh_->value.transpose();  // h_0 = 0
    const Eigen::Index row0 = training_ ? Eigen::Index{t} * batch : 0;
    auto r = r_.middleRows(row0, batch);
    auto z = z_.middleRows(row0, batch);
    auto n = n_.middleRows(row0, batch);
    r = (gi.leftCols(hs) + gh_.leftCols(hs)).array().logistic().matrix();  // biases in gi
    z = (gi.middleCols(hs, hs) + gh_.middleCols(hs, hs)).array().logistic().matrix();
    n = (gi.rightCols(hs).array() + r.array() * gh_.rightCols(hs).array()).tanh().matrix();
    if (training_) {
      ghn_.middleRows(row0, batch) = gh_.rightCols(hs);
      hprev_.middleRows(row0, batch) = h_;
    }
    h_.array() = n.array() + z.array() * (h_.array() - n.array());
    if (h_all != nullptr) h_all->middleCols(Eigen::Index{t} * hs, hs) = h_;
  }
  h_last = h_;
}

template <typename T>
void Gru<T>::ForwardSteps(const std::vector<Matrix<T>>& xs, Matrix<T>& h_last, Matrix<T>* h_all) {
  MPDM_CHECK_ARGUMENT(!xs.empty(), w_ih_->name, "needs at least one step");
  const Eigen::Index batch = xs[0].rows();
  packed_.resize(batch, static_cast<Eigen::Index>(xs.size()) * in_);
  for (std::size_t t = 0; t < xs.size(); ++t) {
    MPDM_CHECK_ARGUMENT(xs[t].rows() == batch && xs[t].cols() == in_, w_ih_->name,
                        "step " + std::to_string(t) + " is " + Shape(xs[t].rows(), xs[t].cols()) +
                            ", expected " + Shape(batch, in_));
    packed_.middleCols(static_cast<Eigen::Index>(t) * in_, in_) = xs[t];
  }
  Forward(packed_, static_cast<int>(xs.size()), h_last, h_all);
}

template <typename T>
void Gru<T>::Backward(const ConstRef<T>& dh_last, const Matrix<T>* dh_all, Matrix<T>* dx) {
  this->CheckBackward(dh_last, dh_all);
  const int batch = batch_, steps = steps_, hs = hidden_, g = 3 * hidden_;

  // dgi_ is vehicle-major like gi_ (one product with the frames in EndBackward), dgh_ step-major
  // like the caches (one product with hprev_).
  Matrix<T>& dgi = gi_;  // the projections are not needed any more: reuse their storage
  Matrix<T> dgh(Eigen::Index{steps} * batch, g);
  Matrix<T> dh = dh_last;
  for (int t = steps - 1; t >= 0; --t) {
    if (dh_all != nullptr) dh += dh_all->middleCols(Eigen::Index{t} * hs, hs);
    const Eigen::Index row0 = Eigen::Index{t} * batch;
    const auto r = r_.middleRows(row0, batch).array();
    const auto z = z_.middleRows(row0, batch).array();
    const auto n = n_.middleRows(row0, batch).array();
    const auto ghn = ghn_.middleRows(row0, batch).array();
    const auto hp = hprev_.middleRows(row0, batch).array();
    Strided<T> dgi_t(dgi.data() + Eigen::Index{t} * g, batch, g,
                     Eigen::OuterStride<>(Eigen::Index{steps} * g));
    auto dgh_t = dgh.middleRows(row0, batch);
    // Pre-activation gradients of n, z, r (in that order: r's needs n's).
    dgi_t.rightCols(hs).array() = dh.array() * (T(1) - z) * (T(1) - n.square());
    dgi_t.middleCols(hs, hs).array() = dh.array() * (hp - n) * z * (T(1) - z);
    dgi_t.leftCols(hs).array() = dgi_t.rightCols(hs).array() * ghn * r * (T(1) - r);
    dgh_t.leftCols(2 * hs) = dgi_t.leftCols(2 * hs);
    dgh_t.rightCols(hs).array() = dgi_t.rightCols(hs).array() * r;
    if (t > 0) {
      dh.array() *= z;
      dh.noalias() += dgh_t * w_hh_->value;
    }
  }
  this->EndBackward(dgh, dx);
}

template <typename T>
void Gru<T>::BackwardSteps(const ConstRef<T>& dh_last, const Matrix<T>* dh_all,
                           std::vector<Matrix<T>>* dxs) {
  const int steps = steps_;
  Matrix<T> dx;
  Backward(dh_last, dh_all, dxs != nullptr ? &dx : nullptr);
  if (dxs == nullptr) return;
  dxs->resize(steps);
  for (int t = 0; t < steps; ++t) (*dxs)[t] = dx.middleCols(Eigen::Index{t} * in_, in_);
}

// ---------------------------------------------------------------------------------------------
// Lstm

template <typename T>
void Lstm<T>::Forward(const ConstRef<T>& x, int steps, Matrix<T>& h_last, Matrix<T>* h_all) {
  const int hs = hidden_, g = 4 * hidden_;
  // Both biases are constant terms of every gate's sum: folded into the input projections once
  // (see Gru::Forward).
  this->BeginForward(x, steps, b_ih_->value + b_hh_->value, h_all);
  const int batch = batch_;

  c_.setZero(batch, hs);
  a_.resize(batch, g);
  if (training_) {
    const Eigen::Index rows = Eigen::Index{batch} * steps;
    gates_.resize(rows, g);
    tanh_c_.resize(rows, hs);
    cprev_.resize(rows, hs);
  }
  for (int t = 0; t < steps; ++t) {
    const ConstStrided<T> gi(gi_.data() + Eigen::Index{t} * g, batch, g,
                             Eigen::OuterStride<>(Eigen::Index{steps} * g));
    a_ = gi;
    if (t > 0) a_.noalias() += h_ * w_hh_->value.transpose();  // h_0 = 0
    if (training_) {
      const Eigen::Index row0 = Eigen::Index{t} * batch;
      hprev_.middleRows(row0, batch) = h_;
      cprev_.middleRows(row0, batch) = c_;
    }
    a_.leftCols(2 * hs) = a_.leftCols(2 * hs).array().logistic().matrix();          // i, f
    a_.middleCols(2 * hs, hs) = a_.middleCols(2 * hs, hs).array().tanh().matrix();  // g
    a_.rightCols(hs) = a_.rightCols(hs).array().logistic().matrix();                // o
    c_.array() = a_.middleCols(hs, hs).array() * c_.array() +
                 a_.leftCols(hs).array() * a_.middleCols(2 * hs, hs).array();
    if (training_) {
      const Eigen::Index row0 = Eigen::Index{t} * batch;
      gates_.middleRows(row0, batch) = a_;
      auto tc = tanh_c_.middleRows(row0, batch);
      tc = c_.array().tanh().matrix();
      h_.array() = a_.rightCols(hs).array() * tc.array();
    } else {
      h_.array() = a_.rightCols(hs).array() * c_.array().tanh();
    }
    if (h_all != nullptr) h_all->middleCols(Eigen::Index{t} * hs, hs) = h_;
  }
  h_last = h_;
}

template <typename T>
void Lstm<T>::Backward(const ConstRef<T>& dh_last, const Matrix<T>* dh_all, Matrix<T>* dx) {
  this->CheckBackward(dh_last, dh_all);
  const int batch = batch_, steps = steps_, hs = hidden_, g = 4 * hidden_;
  // Pre-activation gradients, vehicle-major in gi_'s storage (one product with the frames) and
  // step-major (one product with hprev_): the same numbers in two orders.
  Matrix<T>& dgi = gi_;
  Matrix<T> da(Eigen::Index{steps} * batch, g);
  Matrix<T> dh = dh_last;
  Matrix<T> dc = Matrix<T>::Zero(batch, hs);
  for (int t = steps - 1; t >= 0; --t) {
    if (dh_all != nullptr) dh += dh_all->middleCols(Eigen::Index{t} * hs, hs);
    const Eigen::Index row0 = Eigen::Index{t} * batch;
    const auto gates = gates_.middleRows(row0, batch);
    const auto i = gates.leftCols(hs).array();
    const auto f = gates.middleCols(hs, hs).array();
    const auto gg = gates.middleCols(2 * hs, hs).array();
    const auto o = gates.rightCols(hs).array();
    const auto tc = tanh_c_.middleRows(row0, batch).array();
    const auto cp = cprev_.middleRows(row0, batch).array();
    auto da_t = da.middleRows(row0, batch);
    dc.array() += dh.array() * o * (T(1) - tc.square());
    da_t.leftCols(hs).array() = dc.array() * gg * i * (T(1) - i);
    da_t.middleCols(hs, hs).array() = dc.array() * cp * f * (T(1) - f);
    da_t.middleCols(2 * hs, hs).array() = dc.array() * i * (T(1) - gg.square());
    da_t.rightCols(hs).array() = dh.array() * tc * o * (T(1) - o);
    Strided<T> dgi_t(dgi.data() + Eigen::Index{t} * g, batch, g,
                     Eigen::OuterStride<>(Eigen::Index{steps} * g));
    dgi_t = da_t;
    if (t > 0) {
      dc.array() *= f;
      dh.noalias() = da_t * w_hh_->value;
    }
  }
  this->EndBackward(da, dx);
}

// ---------------------------------------------------------------------------------------------
// Conv2d

template <typename T>
Conv2d<T>::Conv2d(ParameterSet<T>& params, const std::string& name, int in_channels,
                  int out_channels, int kernel_h, int kernel_w, Init init, std::mt19937_64& rng)
    : in_(in_channels), out_(out_channels), kh_(kernel_h), kw_(kernel_w) {
  MPDM_CHECK_ARGUMENT(in_channels > 0 && out_channels > 0 && kernel_h > 0 && kernel_w > 0, name,
                      "channels and kernel sizes must be positive");
  const int fan_in = in_channels * kernel_h * kernel_w;
  w_ = &params.Add(name + ".weight", out_channels, fan_in);
  b_ = &params.Add(name + ".bias", 1, out_channels);
  const int fan_out = out_channels * kernel_h * kernel_w;
  const double bound =
      init == Init::kHe ? std::sqrt(6.0 / fan_in) : std::sqrt(6.0 / (fan_in + fan_out));
  for (Eigen::Index i = 0; i < w_->value.size(); ++i)
    w_->value.data()[i] = static_cast<T>(UniformDraw(rng, -bound, bound));
}

template <typename T>
void Conv2d<T>::Forward(const ConstRef<T>& x, int height, int width, Matrix<T>& y) {
  MPDM_CHECK_ARGUMENT(
      height >= kh_ && width >= kw_, w_->name,
      "map " + Shape(height, width) + " is smaller than the kernel " + Shape(kh_, kw_));
  MPDM_CHECK_ARGUMENT(x.cols() == Eigen::Index{in_} * height * width, w_->name,
                      "input has " + std::to_string(x.cols()) + " columns, expected " +
                          std::to_string(in_) + " channels x " + Shape(height, width));
  const int ho = height - kh_ + 1, wo = width - kw_ + 1, positions = ho * wo;
  batch_ = static_cast<int>(x.rows());
  height_ = height;
  width_ = width;
  cols_.resize(Eigen::Index{batch_} * positions, Eigen::Index{in_} * kh_ * kw_);
  for (int b = 0; b < batch_; ++b) {
    for (int r = 0; r < ho; ++r) {
      for (int s = 0; s < wo; ++s) {
        T* row = cols_.row((Eigen::Index{b} * ho + r) * wo + s).data();
        for (int c = 0; c < in_; ++c)
          for (int u = 0; u < kh_; ++u)
            for (int v = 0; v < kw_; ++v)
              *row++ = x(b, (Eigen::Index{c} * height + r + u) * width + s + v);
      }
    }
  }
  out_rows_.resize(cols_.rows(), out_);
  FillRows(out_rows_, b_->value.row(0));
  out_rows_.noalias() += cols_ * w_->value.transpose();
  y.resize(batch_, Eigen::Index{out_} * positions);
  for (int b = 0; b < batch_; ++b) {
    // The item's positions x K block, transposed to channel-major.
    const auto block = out_rows_.middleRows(Eigen::Index{b} * positions, positions);
    Eigen::Map<Matrix<T>>(y.row(b).data(), out_, positions) = block.transpose();
  }
  if (!training_) cols_.resize(0, cols_.cols());
}

template <typename T>
void Conv2d<T>::Backward(const ConstRef<T>& dy, Matrix<T>* dx) {
  if (!training_) throw std::logic_error(w_->name + ": Backward in inference mode");
  const int ho = height_ - kh_ + 1, wo = width_ - kw_ + 1, positions = ho * wo;
  MPDM_CHECK_ARGUMENT(dy.rows() == batch_ && dy.cols() == Eigen::Index{out_} * positions, w_->name,
                      "output gradient is " + Shape(dy.rows(), dy.cols()) + ", expected " +
                          Shape(batch_, Eigen::Index{out_} * positions));
  Matrix<T>& dout = out_rows_;  // the forward outputs are not needed any more
  for (int b = 0; b < batch_; ++b) {
    const Eigen::Map<const Matrix<T>, 0, Eigen::OuterStride<>> item(
        dy.row(b).data(), out_, positions, Eigen::OuterStride<>(positions));
    dout.middleRows(Eigen::Index{b} * positions, positions) = item.transpose();
  }
  w_->grad.noalias() += dout.transpose() * cols_;
  b_->grad.row(0) += dout.colwise().sum();
  if (dx == nullptr) return;
  const Matrix<T> dcols = dout * w_->value;
  dx->setZero(batch_, Eigen::Index{in_} * height_ * width_);
  for (int b = 0; b < batch_; ++b) {
    for (int r = 0; r < ho; ++r) {
      for (int s = 0; s < wo; ++s) {
        const T* row = dcols.row((Eigen::Index{b} * ho + r) * wo + s).data();
        for (int c = 0; c < in_; ++c)
          for (int u = 0; u < kh_; ++u)
            for (int v = 0; v < kw_; ++v)
              (*dx)(b, (Eigen::Index{c} * height_ + r + u) * width_ + s + v) += *row++;
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// MaxPool2d

template <typename T>
MaxPool2d<T>::MaxPool2d(int kernel_h, int kernel_w, int pad_h, int pad_w)
    : kh_(kernel_h), kw_(kernel_w), ph_(pad_h), pw_(pad_w) {
  MPDM_CHECK_ARGUMENT(kernel_h > 0 && kernel_w > 0, "MaxPool2d", "kernel sizes must be positive");
  MPDM_CHECK_ARGUMENT(pad_h >= 0 && pad_h < kernel_h && pad_w >= 0 && pad_w < kernel_w, "MaxPool2d",
                      "padding must be in [0, kernel)");
}

template <typename T>
void MaxPool2d<T>::Forward(const ConstRef<T>& x, int channels, int height, int width,
                           Matrix<T>& y) {
  MPDM_CHECK_ARGUMENT(
      channels > 0 && height + 2 * ph_ >= kh_ && width + 2 * pw_ >= kw_, "MaxPool2d",
      "map " + Shape(height, width) + " is smaller than the kernel " + Shape(kh_, kw_));
  MPDM_CHECK_ARGUMENT(x.cols() == Eigen::Index{channels} * height * width, "MaxPool2d",
                      "input has " + std::to_string(x.cols()) + " columns, expected " +
                          std::to_string(channels) + " channels x " + Shape(height, width));
  const int ho = OutHeight(height), wo = OutWidth(width);
  const Eigen::Index out_cols = Eigen::Index{channels} * ho * wo;
  in_cols_ = x.cols();
  y.resize(x.rows(), out_cols);
  if (training_) argmax_.resize(static_cast<std::size_t>(x.rows() * out_cols));
  // With pad < kernel and stride = kernel every window holds at least one real entry.
  for (Eigen::Index b = 0; b < x.rows(); ++b) {
    for (int c = 0; c < channels; ++c) {
      for (int r = 0; r < ho; ++r) {
        for (int s = 0; s < wo; ++s) {
          const int r0 = std::max(r * kh_ - ph_, 0), r1 = std::min(r * kh_ - ph_ + kh_, height);
          const int s0 = std::max(s * kw_ - pw_, 0), s1 = std::min(s * kw_ - pw_ + kw_, width);
          Eigen::Index best = (Eigen::Index{c} * height + r0) * width + s0;
          for (int u = r0; u < r1; ++u) {
            for (int v = s0; v < s1; ++v) {
              const Eigen::Index col = (Eigen::Index{c} * height + u) * width + v;
              if (x(b, col) > x(b, best)) best = col;
            }
          }
          const Eigen::Index out = (Eigen::Index{c} * ho + r) * wo + s;
          y(b, out) = x(b, best);
          if (training_) argmax_[static_cast<std::size_t>(b * out_cols + out)] = best;
        }
      }
    }
  }
}

template <typename T>
void MaxPool2d<T>::Backward(const ConstRef<T>& dy, Matrix<T>& dx) {
  if (!training_) throw std::logic_error("MaxPool2d: Backward in inference mode");
  const Eigen::Index out_cols = dy.rows() > 0 ? dy.cols() : 0;
  MPDM_CHECK_ARGUMENT(
      static_cast<std::size_t>(dy.rows() * out_cols) == argmax_.size(), "MaxPool2d",
      "output gradient is " + Shape(dy.rows(), dy.cols()) + ", not the shape of the last Forward");
  dx.setZero(dy.rows(), in_cols_);
  for (Eigen::Index b = 0; b < dy.rows(); ++b)
    for (Eigen::Index k = 0; k < out_cols; ++k)
      dx(b, argmax_[static_cast<std::size_t>(b * out_cols + k)]) += dy(b, k);
}

// ---------------------------------------------------------------------------------------------
// Loss

template <typename T>
void LogSoftmax(const ConstRef<T>& logits, Matrix<T>& out) {
  out.resize(logits.rows(), logits.cols());
  if (logits.cols() == 0) return;
  const Eigen::Matrix<T, Eigen::Dynamic, 1> max = logits.rowwise().maxCoeff();
  out = logits.colwise() - max;
  const Eigen::Matrix<T, Eigen::Dynamic, 1> lse = out.array().exp().rowwise().sum().log().matrix();
  out.colwise() -= lse;
}

template <typename T>
void Softmax(const ConstRef<T>& logits, Matrix<T>& out) {
  LogSoftmax(logits, out);
  out = out.array().exp().matrix();
}

template <typename T>
T SoftmaxNll(const ConstRef<T>& logits, std::span<const int> labels, Matrix<T>* dlogits,
             std::span<const T> weights, T denominator) {
  const Eigen::Index batch = logits.rows(), classes = logits.cols();
  MPDM_CHECK_ARGUMENT(
      static_cast<Eigen::Index>(labels.size()) == batch, "labels",
      std::to_string(labels.size()) + " labels for " + std::to_string(batch) + " rows of logits");
  MPDM_CHECK_ARGUMENT(
      weights.empty() || static_cast<Eigen::Index>(weights.size()) == batch, "weights",
      std::to_string(weights.size()) + " weights for " + std::to_string(batch) + " rows of logits");
  T weight_sum = 0;
  for (Eigen::Index i = 0; i < batch; ++i) {
    MPDM_CHECK_ARGUMENT(labels[i] >= 0 && labels[i] < classes, "labels",
                        "label " + std::to_string(labels[i]) + " of row " + std::to_string(i) +
                            " is not in [0, " + std::to_string(classes) + ")");
    const T w = weights.empty() ? T(1) : weights[i];
    MPDM_CHECK_ARGUMENT(w >= 0, "weights", "weight of row " + std::to_string(i) + " is negative");
    weight_sum += w;
  }
  const T d = denominator > 0 ? denominator : weight_sum;
  Matrix<T> log_p;
  LogSoftmax(logits, log_p);
  if (dlogits != nullptr) dlogits->setZero(batch, classes);
  if (d == 0) return 0;
  T loss = 0;
  for (Eigen::Index i = 0; i < batch; ++i) {
    const T w = (weights.empty() ? T(1) : weights[i]) / d;
    loss -= w * log_p(i, labels[i]);
    if (dlogits != nullptr) {
      dlogits->row(i) = w * log_p.row(i).array().exp().matrix();
      (*dlogits)(i, labels[i]) -= w;
    }
  }
  return loss;
}

// ---------------------------------------------------------------------------------------------
// Adam and clipping

template <typename T>
Adam<T>::Adam(ParameterSet<T>& params, AdamOptions options) : params_(params), options_(options) {
  for (int i = 0; i < params.size(); ++i) {
    const Parameter<T>& p = params[i];
    m_.Add(p.name, static_cast<int>(p.value.rows()), static_cast<int>(p.value.cols()));
    v_.Add(p.name, static_cast<int>(p.value.rows()), static_cast<int>(p.value.cols()));
  }
}

template <typename T>
void Adam<T>::Step() {
  if (!m_.SameLayout(params_)) ThrowLayoutMismatch("Adam::Step");
  ++steps_;
  const AdamOptions& o = options_;
  const double bc1 = 1 - std::pow(o.beta1, steps_);
  const double bc2 = 1 - std::pow(o.beta2, steps_);
  const T step_size = static_cast<T>(o.lr / bc1);
  const T inv_sqrt_bc2 = static_cast<T>(1 / std::sqrt(bc2));
  const T b1 = static_cast<T>(o.beta1), b2 = static_cast<T>(o.beta2);
  const T eps = static_cast<T>(o.eps), wd = static_cast<T>(o.weight_decay);
  const bool coupled_decay = o.weight_decay != 0 && !o.decoupled_weight_decay;
  for (int i = 0; i < params_.size(); ++i) {
    auto theta = params_[i].value.array();
    const auto grad = params_[i].grad.array();
    auto m = m_[i].value.array();
    auto v = v_[i].value.array();
    if (coupled_decay) {
      m = b1 * m + (T(1) - b1) * (grad + wd * theta);
      v = b2 * v + (T(1) - b2) * (grad + wd * theta).square();
    } else {
      if (o.weight_decay != 0) theta *= static_cast<T>(1 - o.lr * o.weight_decay);
      m = b1 * m + (T(1) - b1) * grad;
      v = b2 * v + (T(1) - b2) * grad.square();
    }
    theta -= step_size * m / (v.sqrt() * inv_sqrt_bc2 + eps);
  }
}

template <typename T>
double ClipGradientNorm(ParameterSet<T>& params, double max_norm) {
  CheckArgument(max_norm > 0, "max_norm", "must be positive");
  const double norm = params.GradientNorm();
  if (std::isfinite(norm) && norm > max_norm)
    params.ScaleGradients(static_cast<T>(max_norm / norm));
  return norm;
}

// ---------------------------------------------------------------------------------------------
// Gradient check

GradientCheck CheckGradient(const std::function<double()>& loss, Matrix<double>& x,
                            const Matrix<double>& analytic, double step, int max_entries,
                            std::uint64_t seed) {
  MPDM_CHECK_ARGUMENT(
      analytic.rows() == x.rows() && analytic.cols() == x.cols(), "analytic",
      "is " + Shape(analytic.rows(), analytic.cols()) + ", x is " + Shape(x.rows(), x.cols()));
  std::vector<Eigen::Index> entries(static_cast<std::size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.size(); ++i) entries[i] = i;
  if (max_entries > 0 && x.size() > max_entries) {
    // Partial Fisher-Yates with our own draws: the same subset on every library.
    std::mt19937_64 rng(seed);
    for (int i = 0; i < max_entries; ++i) {
      const auto j =
          i + static_cast<Eigen::Index>(rng() % static_cast<std::uint64_t>(x.size() - i));
      std::swap(entries[i], entries[j]);
    }
    entries.resize(static_cast<std::size_t>(max_entries));
  }
  GradientCheck out;
  double diff2 = 0, analytic2 = 0, numeric2 = 0;
  for (Eigen::Index i : entries) {
    double& xi = x.data()[i];
    const double saved = xi;
    xi = saved + step;
    const double plus = loss();
    xi = saved - step;
    const double minus = loss();
    xi = saved;
    const double numeric = (plus - minus) / (2 * step);
    const double a = analytic.data()[i];
    diff2 += (a - numeric) * (a - numeric);
    analytic2 += a * a;
    numeric2 += numeric * numeric;
    out.max_abs_error = std::max(out.max_abs_error, std::abs(a - numeric));
  }
  const double scale = std::sqrt(std::max(analytic2, numeric2));
  out.relative_error = scale > 0 ? std::sqrt(diff2) / scale : 0;
  out.numeric_norm = std::sqrt(numeric2);
  out.entries = static_cast<int>(entries.size());
  return out;
}

// ---------------------------------------------------------------------------------------------

template class ParameterSet<float>;
template class ParameterSet<double>;
template class Linear<float>;
template class Linear<double>;
template class Relu<float>;
template class Relu<double>;
template class RecurrentLayer<float>;
template class RecurrentLayer<double>;
template class Gru<float>;
template class Gru<double>;
template class Lstm<float>;
template class Lstm<double>;
template class Conv2d<float>;
template class Conv2d<double>;
template class MaxPool2d<float>;
template class MaxPool2d<double>;
template class Adam<float>;
template class Adam<double>;

template float SoftmaxNll<float>(const ConstRef<float>&, std::span<const int>, Matrix<float>*,
                                 std::span<const float>, float);
template double SoftmaxNll<double>(const ConstRef<double>&, std::span<const int>, Matrix<double>*,
                                   std::span<const double>, double);
template void LogSoftmax<float>(const ConstRef<float>&, Matrix<float>&);
template void LogSoftmax<double>(const ConstRef<double>&, Matrix<double>&);
template void Softmax<float>(const ConstRef<float>&, Matrix<float>&);
template void Softmax<double>(const ConstRef<double>&, Matrix<double>&);
template double ClipGradientNorm<float>(ParameterSet<float>&, double);
template double ClipGradientNorm<double>(ParameterSet<double>&, double);

}  // namespace mpdm::nn
