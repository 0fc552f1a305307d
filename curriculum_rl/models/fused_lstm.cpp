// One LSTM layer over a whole batch-first sequence, forward and backward, for the small CPU
// minibatches of PPO-LSTM: the fused core of curriculum_rl/models/lstm_core.py, which builds
// this file with -O3 -march=native and calls it from an autograd function.
//
// In training, nn.LSTM on the CPU runs oneDNN's RNN primitive (aten::mkldnn_rnn_layer and its
// backward). Here each step is one loop in C++ with no ATen call inside: the recurrent product
// by a register-blocked kernel that streams the packed weight once per step, then the gate
// activations in place (a vectorised exp to ~1 ulp). The input projection (forward) and the
// input and weight gradients (backward) are one matrix product each over all steps, through the
// same kernel. Float32, hidden size a multiple of 32, the gate order nn.LSTM's (i, f, g, o).
#include <torch/extension.h>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace {

constexpr int W = 16;  // floats per vector
typedef float vf __attribute__((vector_size(W * 4)));
typedef int32_t vi __attribute__((vector_size(W * 4)));

inline vf load(const float* p) {
  vf v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
inline void store(float* p, vf v) { std::memcpy(p, &v, sizeof(v)); }
inline vf splat(float x) { return vf{} + x; }

// exp(x) to ~1 ulp: x = n ln2 + r, |r| <= ln2 / 2, exp(r) by Cephes' degree-6 polynomial,
// 2^n through the exponent bits. NaN stays NaN.
inline vf vexp(vf x) {
  const vf hi = splat(88.3762626647949f), lo = splat(-87.3365478515625f);
  vf xc = x > hi ? hi : x;
  xc = xc < lo ? lo : xc;
  const vf shift = splat(12582912.0f);  // 1.5 * 2^23: adding it rounds to an integer
  const vf t = xc * splat(1.44269504088896341f) + shift;
  const vf n = t - shift;
  vf r = xc - n * splat(0.693359375f);
  r = r - n * splat(-2.12194440e-4f);
  vf p = splat(1.9875691500e-4f);
  p = p * r + splat(1.3981999507e-3f);
  p = p * r + splat(8.3334519073e-3f);
  p = p * r + splat(4.1665795894e-2f);
  p = p * r + splat(1.6666665459e-1f);
  p = p * r + splat(5.0000001201e-1f);
  const vf y = p * r * r + r + splat(1.0f);
  const vi bits = ((vi)t - 0x4B400000 + 127) << 23;  // t's low mantissa bits hold n
  const vf out = y * (vf)bits;
  return x == x ? out : x;
}

// 1 / d: with AVX-512, the 14-bit reciprocal and one Newton step (~1 ulp), about half the cost
// of a division.
inline vf recip(vf d) {
#ifdef __AVX512F__
  const vf r = (vf)_mm512_rcp14_ps((__m512)d);
  return r * (splat(2.0f) - d * r);
#else
  return splat(1.0f) / d;
#endif
}

inline vf vsigmoid(vf x) { return recip(splat(1.0f) + vexp(-x)); }

// tanh: Cephes' odd polynomial below |x| = 0.625, 1 - 2 / (exp(2x) + 1) above.
inline vf vtanh(vf x) {
  const vf z = x * x;
  vf p = splat(-5.70498872745e-3f);
  p = p * z + splat(2.06390887954e-2f);
  p = p * z + splat(-5.37397155531e-2f);
  p = p * z + splat(1.33314422036e-1f);
  p = p * z + splat(-3.33332819422e-1f);
  const vf small = p * z * x + x;
  const vf large = splat(1.0f) - splat(2.0f) * recip(vexp(x + x) + splat(1.0f));
  const vf ax = x < 0 ? -x : x;
  return ax < splat(0.625f) ? small : large;
}

// Matrix products C[M, N] (+)= A[M, K] @ B[K, N]. B is first packed into column panels of
// `width` (a multiple of W) floats, each [K, width] contiguous and zero-padded past N, so the
// kernel streams it without the cache-set conflicts of a large row stride; C is row-major with
// leading dimension ldc >= the padded width. A's element (m, k) is at A.p[m * A.sm + k * A.sk].
struct Operand {
  const float* p;
  int64_t sm, sk;
};

struct Panels {
  const float* data;
  int64_t K, N, width;
  const float* panel(int64_t n0) const { return data + n0 * K; }
};

// B's element (k, n) is src[k * ldb + n], or src[n * ldb + k] if `transposed`. The panels live
// in `buffer` (reused from call to call: a fresh megabyte would cost its page faults each time).
Panels pack(std::vector<float>& buffer, const float* src, int64_t ldb, bool transposed,
            int64_t K, int64_t N, int64_t width) {
  const int64_t padded_n = (N + width - 1) / width * width;
  if (static_cast<int64_t>(buffer.size()) < padded_n * K) buffer.resize(padded_n * K);
  float* data = buffer.data();
  for (int64_t n0 = 0; n0 < padded_n; n0 += width) {
    float* dst = data + n0 * K;
    const int64_t cols = std::max<int64_t>(0, std::min(width, N - n0));
    if (transposed) {  // 64 rows of the panel at a time: reads along src's rows, writes in L1
      for (int64_t k0 = 0; k0 < K; k0 += 64) {
        const int64_t k1 = std::min(K, k0 + 64);
        for (int64_t c = 0; c < cols; ++c) {
          const float* s = src + (n0 + c) * ldb;
          for (int64_t k = k0; k < k1; ++k) dst[k * width + c] = s[k];
        }
      }
    } else {
      for (int64_t k = 0; k < K; ++k)
        std::memcpy(dst + k * width, src + k * ldb + n0, cols * sizeof(float));
    }
    if (cols < width)
      for (int64_t k = 0; k < K; ++k) std::fill(dst + k * width + cols, dst + (k + 1) * width, 0.0f);
  }
  return {data, K, N, width};
}

// One buffer per operand role and thread (the actor's and the critic's updates may run on two).
std::vector<float>& buffer(int role) {
  thread_local std::vector<float> buffers[5];
  return buffers[role];
}

// `add`: C += A @ B; otherwise C = A @ B, plus `init` (a row, [N]) on every row if given.
template <int MB, int NV>
void block_product(float* C, int64_t ldc, Operand A, const float* panel, int64_t K, bool add,
                   const float* init = nullptr) {
  constexpr int64_t width = NV * W;
  vf acc[MB][NV];
  for (int r = 0; r < MB; ++r)
    for (int v = 0; v < NV; ++v)
      acc[r][v] = add ? load(C + r * ldc + v * W) : init ? load(init + v * W) : vf{};
  for (int64_t k = 0; k < K; ++k) {
    vf b[NV];
    for (int v = 0; v < NV; ++v) b[v] = load(panel + k * width + v * W);
    const float* a = A.p + k * A.sk;
    for (int r = 0; r < MB; ++r) {
      const vf ar = splat(a[r * A.sm]);
      for (int v = 0; v < NV; ++v) acc[r][v] += ar * b[v];
    }
  }
  for (int r = 0; r < MB; ++r)
    for (int v = 0; v < NV; ++v) store(C + r * ldc + v * W, acc[r][v]);
}

template <int MB, int NV>
int64_t rows(float* C, int64_t ldc, Operand A, const float* panel, int64_t m, int64_t M,
             int64_t K, bool add) {
  for (; m + MB <= M; m += MB)
    block_product<MB, NV>(C + m * ldc, ldc, {A.p + m * A.sm, A.sm, A.sk}, panel, K, add);
  return m;
}

template <int NV>
void product_nv(float* C, int64_t ldc, Operand A, const Panels& B, int64_t M, bool add) {
  for (int64_t n0 = 0; n0 < B.N; n0 += NV * W) {
    const float* panel = B.panel(n0);
    float* c = C + n0;
    int64_t m = 0;
    if constexpr (NV <= 2) m = rows<8, NV>(c, ldc, A, panel, m, M, B.K, add);
    if constexpr (NV <= 4) m = rows<4, NV>(c, ldc, A, panel, m, M, B.K, add);
    m = rows<2, NV>(c, ldc, A, panel, m, M, B.K, add);
    rows<1, NV>(c, ldc, A, panel, m, M, B.K, add);
  }
}

// A with many rows, copied into blocks of 8 rows, [M / 8][K][8], so that the kernel reads it
// contiguously whatever its strides (the weight gradients read dg transposed). Rows past the
// last full block stay where they are.
struct RowBlocks {
  const float* data;
  Operand rest;
  int64_t M, K;
};

RowBlocks pack_rows(std::vector<float>& buffer, Operand A, int64_t M, int64_t K) {
  const int64_t blocks = M / 8;
  if (static_cast<int64_t>(buffer.size()) < blocks * K * 8) buffer.resize(blocks * K * 8);
  for (int64_t mb = 0; mb < blocks; ++mb) {
    float* dst = buffer.data() + mb * K * 8;
    const float* src = A.p + mb * 8 * A.sm;
    if (A.sm == 1) {
      for (int64_t k = 0; k < K; ++k) std::memcpy(dst + k * 8, src + k * A.sk, 8 * sizeof(float));
    } else {
      for (int64_t k = 0; k < K; ++k)
        for (int r = 0; r < 8; ++r) dst[k * 8 + r] = src[r * A.sm + k * A.sk];
    }
  }
  return {buffer.data(), {A.p + blocks * 8 * A.sm, A.sm, A.sk}, M, K};
}

// C = A @ B (+ init) for a packed A and B in panels of 2 * W.
void product(float* C, int64_t ldc, const RowBlocks& A, const Panels& B,
             const float* init = nullptr) {
  const int64_t blocks = A.M / 8;
  for (int64_t n0 = 0; n0 < B.N; n0 += 2 * W) {
    const float* panel = B.panel(n0);
    const float* row = init ? init + n0 : nullptr;
    for (int64_t mb = 0; mb < blocks; ++mb)
      block_product<8, 2>(C + mb * 8 * ldc + n0, ldc, {A.data + mb * A.K * 8, 1, 8}, panel, A.K,
                          false, row);
    for (int64_t m = blocks * 8; m < A.M; ++m)
      block_product<1, 2>(C + m * ldc + n0, ldc,
                          {A.rest.p + (m - blocks * 8) * A.rest.sm, A.rest.sm, A.rest.sk}, panel,
                          A.K, false, row);
  }
}

void product(float* C, int64_t ldc, Operand A, const Panels& B, int64_t M, bool add) {
  switch (B.width / W) {
    case 8: return product_nv<8>(C, ldc, A, B, M, add);
    case 4: return product_nv<4>(C, ldc, A, B, M, add);
    case 2: return product_nv<2>(C, ldc, A, B, M, add);
    default: return product_nv<1>(C, ldc, A, B, M, add);
  }
}

// The panel width for M rows of A: few rows (the per-step products at batch 1-7) take wide
// panels, as the weight streams through; many rows take 8 x 2 blocks, as the arithmetic
// bounds them. The width divides N whenever 2 * W does (the products write whole panels, and
// the per-step ones write into unpadded rows of 4H or H columns).
int64_t panel_width(int64_t M, int64_t N) {
  if (M >= 8 || N % (4 * W) != 0) return 2 * W;
  if (M >= 4 || N % (8 * W) != 0) return 4 * W;
  return 8 * W;
}

int64_t padded(int64_t n, int64_t width) { return (n + width - 1) / width * width; }

void check(const at::Tensor& t, const char* name) {
  TORCH_CHECK(t.device().is_cpu() && t.scalar_type() == at::kFloat,
              "fused LSTM: ", name, " must be a float32 CPU tensor");
}

}  // namespace

// x [B, T, I], h0 / c0 [B, H], w_ih [4H, I], w_hh [4H, H], bias [4H] (b_ih + b_hh). Returns
// out [B, T, H] and what the backward needs: the input time-major, xt [T * B, I]; hs [T + 1, B,
// H] (h0 first), cs [T + 1, B, H], tanh(c) [T, B, H] and the activated gates [T, B, 4H].
std::vector<at::Tensor> lstm_forward(const at::Tensor& x, const at::Tensor& h0,
                                     const at::Tensor& c0, const at::Tensor& w_ih,
                                     const at::Tensor& w_hh, const at::Tensor& bias) {
  check(x, "x");
  check(h0, "h0");
  check(c0, "c0");
  check(w_ih, "w_ih");
  check(w_hh, "w_hh");
  check(bias, "bias");
  const int64_t B = x.size(0), T = x.size(1), I = x.size(2), H = h0.size(1), G = 4 * H;
  TORCH_CHECK(H % (2 * W) == 0, "fused LSTM: hidden size must be a multiple of 32, got ", H);
  TORCH_CHECK(w_hh.size(0) == G && w_hh.size(1) == H && w_ih.size(0) == G && w_ih.size(1) == I &&
                  bias.numel() == G && h0.size(0) == B && c0.size(0) == B,
              "fused LSTM: shapes of the weights, states and input do not match");
  TORCH_CHECK(w_ih.is_contiguous() && w_hh.is_contiguous() && bias.is_contiguous() &&
                  h0.is_contiguous() && c0.is_contiguous(),
              "fused LSTM: weights and states must be contiguous");
  const at::Tensor xt = x.transpose(0, 1).contiguous().view({T * B, I});
  at::Tensor gates = at::empty({T, B, G}, x.options());
  at::Tensor hs = at::empty({T + 1, B, H}, x.options());
  at::Tensor cs = at::empty({T + 1, B, H}, x.options());
  at::Tensor tcs = at::empty({T, B, H}, x.options());
  at::Tensor out = at::empty({B, T, H}, x.options());
  float* out_p = out.data_ptr<float>();
  hs[0].copy_(h0);
  cs[0].copy_(c0);
  float* g_all = gates.data_ptr<float>();
  float* h_all = hs.data_ptr<float>();
  float* c_all = cs.data_ptr<float>();
  float* tc_all = tcs.data_ptr<float>();
  const float* bp = bias.data_ptr<float>();
  {
    pybind11::gil_scoped_release no_gil;
    // The input projection for all steps: gates = bias + x @ w_ih^T.
    const Panels wih = pack(buffer(0), w_ih.data_ptr<float>(), I, true, I, G, 2 * W);
    product(g_all, G, pack_rows(buffer(3), {xt.data_ptr<float>(), I, 1}, T * B, I), wih, bp);
    const Panels whh = pack(buffer(1), w_hh.data_ptr<float>(), H, true, H, G, panel_width(B, G));
    for (int64_t t = 0; t < T; ++t) {
      float* g = g_all + t * B * G;
      product(g, G, {h_all + t * B * H, H, 1}, whh, B, true);  // += h_{t-1} @ w_hh^T
      const float* c_prev = c_all + t * B * H;
      float* c_next = c_all + (t + 1) * B * H;
      float* h_next = h_all + (t + 1) * B * H;
      float* tc = tc_all + t * B * H;
      for (int64_t b = 0; b < B; ++b) {
        float* gb = g + b * G;
        for (int64_t j = 0; j < H; j += W) {
          const vf i = vsigmoid(load(gb + j)), f = vsigmoid(load(gb + H + j));
          const vf gg = vtanh(load(gb + 2 * H + j)), o = vsigmoid(load(gb + 3 * H + j));
          const vf c = f * load(c_prev + b * H + j) + i * gg;
          const vf th = vtanh(c);
          store(gb + j, i);
          store(gb + H + j, f);
          store(gb + 2 * H + j, gg);
          store(gb + 3 * H + j, o);
          store(c_next + b * H + j, c);
          store(tc + b * H + j, th);
          store(h_next + b * H + j, o * th);
          store(out_p + (b * T + t) * H + j, o * th);
        }
      }
    }
  }
  return {out, xt, hs, cs, tcs, gates};
}

// Gradients given those of out [B, T, H], h_T and c_T [B, H] (xt to gates from the forward):
// dx [B, T, I] (undefined unless `input_grad`), dh0, dc0 [B, H], dw_ih [4H, I], dw_hh [4H, H],
// dbias [4H].
std::vector<at::Tensor> lstm_backward(const at::Tensor& d_out, const at::Tensor& d_hT,
                                      const at::Tensor& d_cT, const at::Tensor& xt,
                                      const at::Tensor& w_ih, const at::Tensor& w_hh,
                                      const at::Tensor& hs, const at::Tensor& cs,
                                      const at::Tensor& tcs, const at::Tensor& gates,
                                      bool input_grad) {
  const int64_t T = tcs.size(0), B = tcs.size(1), H = hs.size(2), G = 4 * H, I = xt.size(1);
  TORCH_CHECK(w_ih.is_contiguous() && w_hh.is_contiguous(),
              "fused LSTM: the weights must be contiguous");
  const at::Tensor dy = d_out.contiguous();  // [B, T, H]
  at::Tensor dh = d_hT.contiguous().clone();
  at::Tensor dc = d_cT.contiguous().clone();
  const int64_t wide_i = panel_width(T * B, I);
  at::Tensor dx_padded = at::empty({input_grad ? T * B : 0, padded(I, wide_i)}, xt.options());
  at::Tensor dw_ih_padded = at::empty({G, padded(I, 2 * W)}, xt.options());
  at::Tensor dw_hh = at::empty({G, H}, xt.options());
  at::Tensor dbias = at::zeros({G}, xt.options());
  const float* g_all = gates.data_ptr<float>();
  const float* c_all = cs.data_ptr<float>();
  const float* tc_all = tcs.data_ptr<float>();
  const float* y_all = dy.data_ptr<float>();
  std::vector<float>& dg_buffer = buffer(4);  // the gates' gradients, [T, B, 4H]
  if (static_cast<int64_t>(dg_buffer.size()) < T * B * G) dg_buffer.resize(T * B * G);
  float* dg_all = dg_buffer.data();
  float* db_p = dbias.data_ptr<float>();
  float* dh_p = dh.data_ptr<float>();
  float* dc_p = dc.data_ptr<float>();
  {
    pybind11::gil_scoped_release no_gil;
    const Panels whh = pack(buffer(1), w_hh.data_ptr<float>(), H, false, G, H, panel_width(B, H));
    const vf one = splat(1.0f);
    for (int64_t t = T - 1; t >= 0; --t) {
      const float* g = g_all + t * B * G;
      const float* c_prev = c_all + t * B * H;
      const float* tc = tc_all + t * B * H;
      float* d = dg_all + t * B * G;
      for (int64_t b = 0; b < B; ++b) {
        const float* gb = g + b * G;
        float* db = d + b * G;
        for (int64_t j = 0; j < H; j += W) {
          const int64_t k = b * H + j;
          const vf i = load(gb + j), f = load(gb + H + j);
          const vf gg = load(gb + 2 * H + j), o = load(gb + 3 * H + j);
          const vf th = load(tc + k);
          const vf dhv = load(dh_p + k) + load(y_all + (b * T + t) * H + j);
          const vf dcv = load(dc_p + k) + dhv * o * (one - th * th);
          const vf d_i = dcv * gg * i * (one - i), d_f = dcv * load(c_prev + k) * f * (one - f);
          const vf d_g = dcv * i * (one - gg * gg), d_o = dhv * th * o * (one - o);
          store(db + j, d_i);
          store(db + H + j, d_f);
          store(db + 2 * H + j, d_g);
          store(db + 3 * H + j, d_o);
          store(db_p + j, load(db_p + j) + d_i);
          store(db_p + H + j, load(db_p + H + j) + d_f);
          store(db_p + 2 * H + j, load(db_p + 2 * H + j) + d_g);
          store(db_p + 3 * H + j, load(db_p + 3 * H + j) + d_o);
          store(dc_p + k, dcv * f);
        }
      }
      product(dh_p, H, {d, G, 1}, whh, B, false);  // dh_{t-1} = dgates_t @ w_hh
    }
    // dx = dg @ w_ih, dw_ih = dg^T @ x, dw_hh = dg^T @ h_{t-1}, over all steps at once.
    if (input_grad) {
      const Panels wih = pack(buffer(0), w_ih.data_ptr<float>(), I, false, G, I, wide_i);
      product(dx_padded.data_ptr<float>(), dx_padded.size(1), {dg_all, G, 1}, wih, T * B, false);
    }
    const RowBlocks dg_t = pack_rows(buffer(3), {dg_all, 1, G}, G, T * B);
    const Panels x_panels = pack(buffer(1), xt.data_ptr<float>(), I, false, T * B, I, 2 * W);
    product(dw_ih_padded.data_ptr<float>(), dw_ih_padded.size(1), dg_t, x_panels);
    const Panels h_panels = pack(buffer(2), hs.data_ptr<float>(), H, false, T * B, H, 2 * W);
    product(dw_hh.data_ptr<float>(), H, dg_t, h_panels);
  }
  at::Tensor dx = input_grad
                      ? dx_padded.narrow(1, 0, I).view({T, B, I}).transpose(0, 1).contiguous()
                      : at::Tensor();
  at::Tensor dw_ih = dw_ih_padded.narrow(1, 0, I).contiguous();
  return {dx, dh, dc, dw_ih, dw_hh, dbias};
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("forward", &lstm_forward, "one LSTM layer over a batch-first sequence");
  m.def("backward", &lstm_backward, "its gradients");
}
