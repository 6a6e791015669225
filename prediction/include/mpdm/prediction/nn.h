#pragma once
// The neural-network core of the behaviour models: named parameters, layers with forward and
// backward passes on batches, the softmax negative log-likelihood loss, Adam and gradient
// clipping. Eigen only.
//
// Conventions
// - Every layer is templated on the scalar: float for training and inference, double for the
//   gradient checks. Only float and double are instantiated (in nn.cc).
// - A batch is a row-major matrix with one row per batch item.
// - Weights follow PyTorch's layout and names (Linear: weight out x in, bias 1 x out; GRU:
//   weight_ih 3H x in, weight_hh 3H x H, biases 1 x 3H, gates in the order r, z, n; LSTM: 4H,
//   gates i, f, g, o; Conv2d: weight K x (C kh kw)), so a file
//   written here can be checked against, or loaded into, the PyTorch reference.
// - Forward caches what Backward needs while the layer is in training mode (the default);
//   set_training(false) skips the caches (inference) and makes Backward a logic error.
// - Backward ACCUMULATES parameter gradients (+=) and overwrites input gradients. Zeroing is the
//   caller's job (ParameterSet::ZeroGrad), so gradients of several backward passes, or of
//   several replicas (ParameterSet::AddGradientsFrom), can be summed.
// - Data-parallel training: every model replica owns its ParameterSet (values, gradients) and its
//   caches, so two replicas can run Forward/Backward on two halves of a batch on two threads
//   without sharing anything; afterwards the gradients are summed into one set, the optimiser
//   steps there and the values are copied back (CopyValuesFrom). For the summed gradient to equal
//   the full batch's, each half's loss must use the full batch's denominator (SoftmaxNll).
// - Deterministic given the seed: initialisation draws from std::mt19937_64 (whose output the
//   standard fixes) through our own uniform mapping (the standard distributions differ between
//   libraries); no threads, no unordered containers.

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace mpdm::nn {

template <typename T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// Read-only view of a row-major matrix, a Map of one or a block of consecutive columns of one
// (contiguous rows, any row stride): no copy.
template <typename T>
using ConstRef = Eigen::Ref<const Matrix<T>>;

// A named tensor: its value and the gradient of the loss with respect to it (same shape).
template <typename T>
struct Parameter {
  std::string name;
  Matrix<T> value;
  Matrix<T> grad;
};

// Ordered set of parameters (registration order), the unit of the optimiser, of saving and of
// replication. Owns the parameters; their addresses are stable for the set's lifetime, also
// across moves of the set, so layers keep pointers to theirs.
template <typename T>
class ParameterSet {
 public:
  ParameterSet() = default;
  ParameterSet(const ParameterSet&) = delete;
  ParameterSet& operator=(const ParameterSet&) = delete;
  ParameterSet(ParameterSet&&) noexcept = default;
  ParameterSet& operator=(ParameterSet&&) noexcept = default;

  // Registers a rows x cols parameter, value and gradient zero.
  // Throws std::invalid_argument if the name is empty or already taken, or a size is negative.
  Parameter<T>& Add(std::string name, int rows, int cols);

  int size() const { return static_cast<int>(params_.size()); }
  Parameter<T>& operator[](int i) { return *params_[i]; }
  const Parameter<T>& operator[](int i) const { return *params_[i]; }
  // nullptr if there is no parameter of that name.
  Parameter<T>* Find(std::string_view name);
  const Parameter<T>* Find(std::string_view name) const;
  std::int64_t NumScalars() const;

  void ZeroGrad();
  // True if `other` has the same names and shapes in the same order.
  template <typename U>
  bool SameLayout(const ParameterSet<U>& other) const;
  // Replication. Throw std::invalid_argument unless SameLayout(other).
  template <typename U>
  void CopyValuesFrom(const ParameterSet<U>& other);  // values only (cast), gradients untouched
  void AddGradientsFrom(const ParameterSet& other);
  void ScaleGradients(T factor);
  // Euclidean norm of all gradients together (accumulated in double).
  double GradientNorm() const;

 private:
  std::vector<std::unique_ptr<Parameter<T>>> params_;
};

// Uniform initialisation. Biases are always zero.
enum class Init {
  kXavier,  // Glorot & Bengio: U(+-sqrt(6 / (fan_in + fan_out))); layers followed by softmax/none
  kHe,      // He et al.: U(+-sqrt(6 / fan_in)); layers followed by ReLU
};

// U[lo, hi) from the top 53 bits of one draw: the same numbers on every standard library.
double UniformDraw(std::mt19937_64& rng, double lo, double hi);

// Fully connected layer: y = x W^T + b, x batch x in, W out x in ("NAME.weight"), b 1 x out
// ("NAME.bias").
template <typename T>
class Linear {
 public:
  Linear(ParameterSet<T>& params, const std::string& name, int in, int out, Init init,
         std::mt19937_64& rng);
  int in() const { return in_; }
  int out() const { return out_; }
  void set_training(bool training) { training_ = training; }

  // Precondition (checked): x.cols() == in(). y (not x's storage) is resized as needed, its
  // storage reused otherwise.
  void Forward(const ConstRef<T>& x, Matrix<T>& y);
  // dy: batch x out of the last Forward. Accumulates dW, db; writes dx (batch x in) if non-null.
  void Backward(const ConstRef<T>& dy, Matrix<T>* dx);

  Parameter<T>& weight() { return *w_; }
  Parameter<T>& bias() { return *b_; }

 private:
  int in_, out_;
  bool training_ = true;
  Parameter<T>* w_;
  Parameter<T>* b_;
  Matrix<T> x_;  // input of the last training Forward
};

// max(x, 0) elementwise.
template <typename T>
class Relu {
 public:
  void set_training(bool training) { training_ = training; }
  // y may be x itself (in place).
  void Forward(const ConstRef<T>& x, Matrix<T>& y);
  // dx may be the matrix dy refers to. At 0 the derivative is taken as 0.
  void Backward(const ConstRef<T>& dy, Matrix<T>& dx);

 private:
  bool training_ = true;
  Matrix<T> y_;
};

// What Gru and Lstm have in common: the sizes, the four tensors of PyTorch's layout with `gates`
// blocks of H rows, the frame-major input and the input projections of all steps at once. Only
// the gate equations differ, so those are all the layers add.
template <typename T>
class RecurrentLayer {
 public:
  int input_size() const { return in_; }
  int hidden_size() const { return hidden_; }
  void set_training(bool training) { training_ = training; }

 protected:
  // Registers "NAME.weight_ih" (gates H x in), "NAME.weight_hh" (gates H x H), "NAME.bias_ih",
  // "NAME.bias_hh" (1 x gates H), initialised as PyTorch does, U(+-1/sqrt(H)) for all four.
  RecurrentLayer(ParameterSet<T>& params, const std::string& name, int gates, int input_size,
                 int hidden_size, std::mt19937_64& rng);

  // The start of Forward: checks x, sets batch_ and steps_, writes gi_ = bias + frames W_ih^T
  // (bias 1 x gates H: the biases that are constant terms of the pre-activations, which the
  // layer chooses), h_ = 0 and sizes hprev_ (training) and h_all (if non-null).
  void BeginForward(const ConstRef<T>& x, int steps, const ConstRef<T>& bias, Matrix<T>* h_all);
  // Backward's preconditions (throw std::logic_error, std::invalid_argument).
  void CheckBackward(const ConstRef<T>& dh_last, const Matrix<T>* dh_all) const;
  // The end of Backward: gi_ must hold the input projections' pre-activation gradients
  // (vehicle-major like the frames), dgh the hidden projections' (step-major like hprev_).
  // Accumulates the four parameter gradients, writes dx if non-null and consumes gi_.
  void EndBackward(const Matrix<T>& dgh, Matrix<T>* dx);

  int in_, hidden_;
  bool training_ = true;
  Parameter<T>* w_ih_;
  Parameter<T>* w_hh_;
  Parameter<T>* b_ih_;
  Parameter<T>* b_hh_;
  int batch_ = 0, steps_ = 0;
  Matrix<T> x_;   // frame-major input, viewed as (batch * steps) x in
  Matrix<T> gi_;  // (batch * steps) x gates H, row b * steps + t: W_i x + the folded biases
  Matrix<T> h_;   // batch x H, the running state
  // Cache of training, step-major ((steps * batch) x H, block t = rows t*batch ..): the state
  // before the step.
  Matrix<T> hprev_;
};

// Gated recurrent unit (Cho et al. 2014) with PyTorch's gate convention, h_0 = 0:
//   r = sigma(W_ir x + b_ir + W_hr h + b_hr)
//   z = sigma(W_iz x + b_iz + W_hz h + b_hz)
//   n = tanh(W_in x + b_in + r * (W_hn h + b_hn))
//   h' = (1 - z) * n + z * h
// Parameters "NAME.weight_ih" (3H x in), "NAME.weight_hh" (3H x H), "NAME.bias_ih",
// "NAME.bias_hh" (1 x 3H), rows in the order r, z, n; initialised as PyTorch does,
// U(+-1/sqrt(H)) for all four. The same weights are applied to every batch row (vehicle).
template <typename T>
class Gru : public RecurrentLayer<T> {
 public:
  Gru(ParameterSet<T>& params, const std::string& name, int input_size, int hidden_size,
      std::mt19937_64& rng)
      : RecurrentLayer<T>(params, name, 3, input_size, hidden_size, rng) {}

  // x: batch x (steps * input_size), frame-major (row b = [x_b(0), x_b(1), ...]), steps >= 1.
  // Writes the last hidden state (batch x H) and, if h_all is non-null, all of them,
  // frame-major (batch x (steps * H)).
  void Forward(const ConstRef<T>& x, int steps, Matrix<T>& h_last, Matrix<T>* h_all = nullptr);
  // The same over a list of steps, each batch x input_size.
  void ForwardSteps(const std::vector<Matrix<T>>& xs, Matrix<T>& h_last,
                    Matrix<T>* h_all = nullptr);
  // Backpropagation through time. dh_last: gradient of the last state (batch x H); dh_all, if
  // non-null, gradients of every state (batch x (steps * H), frame-major), added to it. Writes
  // dx (batch x (steps * input_size), frame-major) if non-null. Once per training Forward (it
  // consumes the step buffers; a second call throws std::invalid_argument).
  void Backward(const ConstRef<T>& dh_last, const Matrix<T>* dh_all, Matrix<T>* dx);
  // Backward with dx as a list of steps (after ForwardSteps).
  void BackwardSteps(const ConstRef<T>& dh_last, const Matrix<T>* dh_all,
                     std::vector<Matrix<T>>* dxs);

 private:
  using Base = RecurrentLayer<T>;
  using Base::b_hh_, Base::b_ih_, Base::batch_, Base::gi_, Base::h_, Base::hidden_, Base::hprev_,
      Base::in_, Base::steps_, Base::training_, Base::w_hh_, Base::w_ih_;

  // gi_ holds W_i x + b_i + [b_hr, b_hz, 0].
  Matrix<T> gh_;      // batch x 3H of the current step: W_h h + [0, 0, b_hn]
  Matrix<T> bias_;    // 1 x 3H
  Matrix<T> packed_;  // ForwardSteps' frame-major input
  // Caches of training, laid out as hprev_: the gates and W_hn h + b_hn.
  Matrix<T> r_, z_, n_, ghn_;
};

// Long short-term memory (Hochreiter & Schmidhuber 1997) with PyTorch's gate convention and
// h_0 = c_0 = 0:
//   i = sigma(W_ii x + b_ii + W_hi h + b_hi)     f = sigma(W_if x + b_if + W_hf h + b_hf)
//   g = tanh(W_ig x + b_ig + W_hg h + b_hg)      o = sigma(W_io x + b_io + W_ho h + b_ho)
//   c' = f * c + i * g                           h' = o * tanh(c')
// Parameters "NAME.weight_ih" (4H x in), "NAME.weight_hh" (4H x H), "NAME.bias_ih",
// "NAME.bias_hh" (1 x 4H), rows in the order i, f, g, o; initialised as PyTorch does,
// U(+-1/sqrt(H)) for all four. Same batch layout and call contract as Gru (Forward and Backward).
template <typename T>
class Lstm : public RecurrentLayer<T> {
 public:
  Lstm(ParameterSet<T>& params, const std::string& name, int input_size, int hidden_size,
       std::mt19937_64& rng)
      : RecurrentLayer<T>(params, name, 4, input_size, hidden_size, rng) {}

  // As Gru::Forward: x batch x (steps * input_size) frame-major, steps >= 1; the last hidden
  // state (batch x H) and, if h_all is non-null, all of them (batch x (steps * H)).
  void Forward(const ConstRef<T>& x, int steps, Matrix<T>& h_last, Matrix<T>* h_all = nullptr);
  // As Gru::Backward: once per training Forward (a second call throws std::invalid_argument).
  // The cell state is internal: only hidden-state gradients come in.
  void Backward(const ConstRef<T>& dh_last, const Matrix<T>* dh_all, Matrix<T>* dx);

 private:
  using Base = RecurrentLayer<T>;
  using Base::b_hh_, Base::b_ih_, Base::batch_, Base::gi_, Base::h_, Base::hidden_, Base::hprev_,
      Base::steps_, Base::training_, Base::w_hh_, Base::w_ih_;

  // gi_ holds W_i x + b_i + b_h.
  Matrix<T> a_;  // batch x 4H: the current step's pre-activations
  Matrix<T> c_;
  // Caches of training, step-major ((steps * batch) x .., block t = rows t*batch ..): the
  // activated gates [i, f, g, o], tanh(c') and the cell states before the step.
  Matrix<T> gates_, tanh_c_, cprev_;
};

// 2-D convolution (cross-correlation, as PyTorch's Conv2d) with valid padding and stride 1 on a
// batch of C x H x W maps, each batch row one map flattened channel-major then row-major (NCHW):
//   y[k, r, s] = b[k] + sum_{c, u, v} W[k, c, u, v] x[c, r + u, s + v]
// Output K x (H - kh + 1) x (W - kw + 1), flattened the same way. Parameters "NAME.weight"
// (K x (C * kh * kw), PyTorch's K x C x kh x kw flattened) and "NAME.bias" (1 x K).
template <typename T>
class Conv2d {
 public:
  Conv2d(ParameterSet<T>& params, const std::string& name, int in_channels, int out_channels,
         int kernel_h, int kernel_w, Init init, std::mt19937_64& rng);
  int in_channels() const { return in_; }
  int out_channels() const { return out_; }
  void set_training(bool training) { training_ = training; }

  // Preconditions (checked, std::invalid_argument): height >= kernel_h, width >= kernel_w,
  // x.cols() == in_channels * height * width.
  void Forward(const ConstRef<T>& x, int height, int width, Matrix<T>& y);
  // dy: batch x (K * H_out * W_out) of the last Forward. Accumulates dW, db; writes dx if
  // non-null.
  void Backward(const ConstRef<T>& dy, Matrix<T>* dx);

  Parameter<T>& weight() { return *w_; }
  Parameter<T>& bias() { return *b_; }

 private:
  int in_, out_, kh_, kw_;
  bool training_ = true;
  Parameter<T>* w_;
  Parameter<T>* b_;
  int batch_ = 0, height_ = 0, width_ = 0;
  // im2col: (batch * H_out * W_out) x (C * kh * kw), one row per output position, so that the
  // whole batch is one matrix product.
  Matrix<T> cols_;
  Matrix<T> out_rows_;  // (batch * H_out * W_out) x K
};

// 2-D max pooling, stride = kernel, on the same NCHW rows as Conv2d. Each dimension is padded on
// both sides by pad (padding never wins: windows take the max of their real entries), output
// size (H + 2 pad_h - kh) / kh + 1 per dimension (PyTorch's MaxPool2d with floor mode).
// Gradients go to each window's maximum (the first one on ties).
template <typename T>
class MaxPool2d {
 public:
  // Preconditions (checked): kernel sizes positive, 0 <= pad < kernel.
  MaxPool2d(int kernel_h, int kernel_w, int pad_h = 0, int pad_w = 0);
  void set_training(bool training) { training_ = training; }
  int OutHeight(int height) const { return (height + 2 * ph_ - kh_) / kh_ + 1; }
  int OutWidth(int width) const { return (width + 2 * pw_ - kw_) / kw_ + 1; }

  // x: batch x (channels * height * width); every window must hold a real entry (checked).
  void Forward(const ConstRef<T>& x, int channels, int height, int width, Matrix<T>& y);
  void Backward(const ConstRef<T>& dy, Matrix<T>& dx);

 private:
  int kh_, kw_, ph_, pw_;
  bool training_ = true;
  Eigen::Index in_cols_ = 0;
  std::vector<Eigen::Index> argmax_;  // batch x out entries: the input column of each maximum
};

// Softmax negative log-likelihood with log-sum-exp (stable for any logits):
//   loss = sum_i w_i * (logsumexp(logits_i) - logits_i[label_i]) / D
// with w_i = 1 if `weights` is empty, D = `denominator` if > 0, else sum_i w_i (the weighted
// mean over the batch; the plain mean without weights). Pass the whole batch's denominator when a
// replica processes part of it, so the parts' losses and gradients add up to the whole's.
// Writes dloss/dlogits (same shape as logits) if dlogits is non-null. A zero denominator (all
// weights zero) gives loss 0 and zero gradients.
// Preconditions (checked, std::invalid_argument): labels.size() == logits.rows(), every label in
// [0, logits.cols()), weights empty or of that size and >= 0.
template <typename T>
T SoftmaxNll(const ConstRef<T>& logits, std::span<const int> labels, Matrix<T>* dlogits,
             std::span<const T> weights = {}, T denominator = 0);

// Row-wise log(softmax(logits)) and softmax, stable; out may not alias logits.
template <typename T>
void LogSoftmax(const ConstRef<T>& logits, Matrix<T>& out);
template <typename T>
void Softmax(const ConstRef<T>& logits, Matrix<T>& out);

// Adam (Kingma & Ba 2015, Algorithm 1) with bias correction:
//   g = grad (+ weight_decay * theta unless decoupled)
//   m = beta1 m + (1 - beta1) g,  v = beta2 v + (1 - beta2) g^2
//   theta -= lr * (m / (1 - beta1^t)) / (sqrt(v / (1 - beta2^t)) + eps)
// With decoupled_weight_decay (Loshchilov & Hutter's AdamW) theta is first multiplied by
// (1 - lr * weight_decay) and the gradient is left alone.
struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.0;
  bool decoupled_weight_decay = false;
};

template <typename T>
class Adam {
 public:
  // Keeps a reference to `params`, which must outlive the optimiser and keep its layout.
  Adam(ParameterSet<T>& params, AdamOptions options);
  // One update from the current gradients (which it does not zero).
  void Step();
  // Mutable so that a schedule can change lr between steps.
  AdamOptions& options() { return options_; }
  int steps() const { return steps_; }
  // The moment estimates, one per parameter of the same name and shape (their gradients are
  // unused): for checkpoints, e.g. with SaveParameters. Restoring: set the values and steps.
  ParameterSet<T>& first_moments() { return m_; }
  ParameterSet<T>& second_moments() { return v_; }
  void set_steps(int steps) { steps_ = steps; }

 private:
  ParameterSet<T>& params_;
  AdamOptions options_;
  int steps_ = 0;
  ParameterSet<T> m_, v_;
};

// Scales all gradients together so that their global norm is at most max_norm (> 0). Returns the
// norm before clipping. A non-finite norm is returned and the gradients are left unchanged (the
// caller should skip the step).
template <typename T>
double ClipGradientNorm(ParameterSet<T>& params, double max_norm);

// Finite-difference check of a gradient, for tests of layers and models (double precision).
// Perturbs entries of x by +-step, evaluates loss() (which must read x) and compares the central
// differences with `analytic` (d loss / d x, computed beforehand at the unperturbed x). All
// entries, or a deterministic random subset of max_entries of them if max_entries > 0. x is
// restored. relative_error = ||analytic - numeric|| / max(||analytic||, ||numeric||) over the
// checked entries (0 if both vanish).
struct GradientCheck {
  double relative_error = 0;
  double max_abs_error = 0;
  double numeric_norm = 0;
  int entries = 0;
};
GradientCheck CheckGradient(const std::function<double()>& loss, Matrix<double>& x,
                            const Matrix<double>& analytic, double step = 1e-5, int max_entries = 0,
                            std::uint64_t seed = 0);

// ---------------------------------------------------------------------------------------------
// Template members of ParameterSet that convert between scalars.

template <typename T>
template <typename U>
bool ParameterSet<T>::SameLayout(const ParameterSet<U>& other) const {
  if (size() != other.size()) return false;
  for (int i = 0; i < size(); ++i) {
    const Parameter<T>& a = (*this)[i];
    const Parameter<U>& b = other[i];
    if (a.name != b.name || a.value.rows() != b.value.rows() || a.value.cols() != b.value.cols())
      return false;
  }
  return true;
}

[[noreturn]] void ThrowLayoutMismatch(std::string_view operation);

template <typename T>
template <typename U>
void ParameterSet<T>::CopyValuesFrom(const ParameterSet<U>& other) {
  if (!SameLayout(other)) ThrowLayoutMismatch("CopyValuesFrom");
  for (int i = 0; i < size(); ++i) (*this)[i].value = other[i].value.template cast<T>();
}

extern template class ParameterSet<float>;
extern template class ParameterSet<double>;
extern template class Linear<float>;
extern template class Linear<double>;
extern template class Relu<float>;
extern template class Relu<double>;
extern template class RecurrentLayer<float>;
extern template class RecurrentLayer<double>;
extern template class Gru<float>;
extern template class Gru<double>;
extern template class Lstm<float>;
extern template class Lstm<double>;
extern template class Conv2d<float>;
extern template class Conv2d<double>;
extern template class MaxPool2d<float>;
extern template class MaxPool2d<double>;
extern template class Adam<float>;
extern template class Adam<double>;

}  // namespace mpdm::nn
