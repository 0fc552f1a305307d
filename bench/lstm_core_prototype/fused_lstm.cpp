// One LSTM layer over a whole sequence, forward and backward, for small CPU minibatches: the
// input projection as one matrix product, one matrix-vector product per step and direction, the
// weight gradients as three matrix products at the end (nn.LSTM's backward accumulates them step
// by step). A prototype for bench/lstm_core_prototype/run.py, not used by the trainer.
#include <torch/extension.h>

#include <vector>

// x [B, T, I] (batch first), h0/c0 [B, H], w_ih [4H, I], w_hh [4H, H], bias [4H] (b_ih + b_hh).
// Returns out [B, T, H] and what backward needs: hs [T + 1, B, H] (h0 first), cs [T + 1, B, H],
// tanh(c) [T, B, H], gates [T, B, 4H] (activated: i, f, g, o as in torch.nn.LSTM).
std::vector<at::Tensor> lstm_forward(const at::Tensor& x, const at::Tensor& h0,
                                     const at::Tensor& c0, const at::Tensor& w_ih,
                                     const at::Tensor& w_hh, const at::Tensor& bias) {
  const int64_t B = x.size(0), T = x.size(1), I = x.size(2), H = h0.size(1);
  at::Tensor xt = x.transpose(0, 1).contiguous().view({T * B, I});
  at::Tensor gates = at::addmm(bias, xt, w_ih.t()).view({T, B, 4 * H});
  at::Tensor hs = at::empty({T + 1, B, H}, x.options());
  at::Tensor cs = at::empty({T + 1, B, H}, x.options());
  at::Tensor tcs = at::empty({T, B, H}, x.options());
  hs[0].copy_(h0);
  cs[0].copy_(c0);
  const at::Tensor w_hh_t = w_hh.t();
  float* g_all = gates.data_ptr<float>();
  float* h_all = hs.data_ptr<float>();
  float* c_all = cs.data_ptr<float>();
  float* tc_all = tcs.data_ptr<float>();
  for (int64_t t = 0; t < T; ++t) {
    at::Tensor g_t = gates.select(0, t);
    g_t.addmm_(hs.select(0, t), w_hh_t);
    // The transcendental functions through ATen's vectorised kernels (scalar libm calls
    // cost more than the matrix product at B > 1).
    g_t.narrow(1, 0, 2 * H).sigmoid_();
    g_t.narrow(1, 2 * H, H).tanh_();
    g_t.narrow(1, 3 * H, H).sigmoid_();
    const float* g = g_all + t * B * 4 * H;
    const float* c_prev = c_all + t * B * H;
    float* c_next = c_all + (t + 1) * B * H;
    for (int64_t b = 0; b < B; ++b) {
      const float* gb = g + b * 4 * H;
      for (int64_t j = 0; j < H; ++j) {
        c_next[b * H + j] = gb[H + j] * c_prev[b * H + j] + gb[j] * gb[2 * H + j];
      }
    }
    at::Tensor tc_t = tcs.select(0, t);
    at::tanh_out(tc_t, cs.select(0, t + 1));
    const float* tc = tc_all + t * B * H;
    float* h_next = h_all + (t + 1) * B * H;
    for (int64_t b = 0; b < B; ++b) {
      const float* o = g + b * 4 * H + 3 * H;
      for (int64_t j = 0; j < H; ++j) h_next[b * H + j] = o[j] * tc[b * H + j];
    }
  }
  at::Tensor out = hs.narrow(0, 1, T).transpose(0, 1).contiguous();
  return {out, hs, cs, tcs, gates};
}

// Gradients of lstm_forward given those of out [B, T, H], h_T and c_T [B, H]:
// dx [B, T, I], dh0, dc0 [B, H], dw_ih, dw_hh, dbias.
std::vector<at::Tensor> lstm_backward(const at::Tensor& d_out, const at::Tensor& d_hT,
                                      const at::Tensor& d_cT, const at::Tensor& x,
                                      const at::Tensor& w_ih, const at::Tensor& w_hh,
                                      const at::Tensor& hs, const at::Tensor& cs,
                                      const at::Tensor& tcs, const at::Tensor& gates) {
  const int64_t B = x.size(0), T = x.size(1), I = x.size(2), H = hs.size(2);
  at::Tensor dy = d_out.transpose(0, 1).contiguous();  // [T, B, H]
  at::Tensor dg = at::empty({T, B, 4 * H}, x.options());
  at::Tensor dh = d_hT.clone().contiguous();
  at::Tensor dc = d_cT.clone().contiguous();
  const float* g_all = gates.data_ptr<float>();
  const float* c_all = cs.data_ptr<float>();
  const float* tc_all = tcs.data_ptr<float>();
  const float* y_all = dy.data_ptr<float>();
  float* dg_all = dg.data_ptr<float>();
  float* dh_p = dh.data_ptr<float>();
  float* dc_p = dc.data_ptr<float>();
  for (int64_t t = T - 1; t >= 0; --t) {
    const float* g = g_all + t * B * 4 * H;
    const float* c_prev = c_all + t * B * H;
    const float* tc = tc_all + t * B * H;
    const float* y = y_all + t * B * H;
    float* d = dg_all + t * B * 4 * H;
    for (int64_t b = 0; b < B; ++b) {
      const float* gb = g + b * 4 * H;
      float* db = d + b * 4 * H;
      for (int64_t j = 0; j < H; ++j) {
        const int64_t k = b * H + j;
        const float i = gb[j], f = gb[H + j], gg = gb[2 * H + j], o = gb[3 * H + j];
        const float th = tc[k];
        const float dhv = dh_p[k] + y[k];
        const float dcv = dc_p[k] + dhv * o * (1.0f - th * th);
        db[j] = dcv * gg * i * (1.0f - i);
        db[H + j] = dcv * c_prev[k] * f * (1.0f - f);
        db[2 * H + j] = dcv * i * (1.0f - gg * gg);
        db[3 * H + j] = dhv * th * o * (1.0f - o);
        dc_p[k] = dcv * f;
      }
    }
    at::mm_out(dh, dg.select(0, t), w_hh);
  }
  at::Tensor dg2 = dg.view({T * B, 4 * H});
  at::Tensor xt = x.transpose(0, 1).contiguous().view({T * B, I});
  at::Tensor dx = dg2.mm(w_ih).view({T, B, I}).transpose(0, 1).contiguous();
  at::Tensor dw_ih = dg2.t().mm(xt);
  at::Tensor dw_hh = dg2.t().mm(hs.narrow(0, 0, T).reshape({T * B, H}));
  at::Tensor dbias = dg2.sum(0);
  return {dx, dh, dc, dw_ih, dw_hh, dbias};
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("forward", &lstm_forward, "LSTM layer forward over a sequence");
  m.def("backward", &lstm_backward, "LSTM layer backward over a sequence");
}
