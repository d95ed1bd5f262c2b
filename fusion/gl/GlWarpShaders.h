#pragma once
// GlWarp's GLSL. Programs are put together from parts, so that every program computes a
// cell the same way, term for term:
//   - one model (warp(), accumulate()): kVertexShader, a full-screen triangle, with
//     kFragmentUniforms + kPolarCellAt + kPolarCellFragment + kCellPolarOfUniforms + either kCumOfModel +
//     kBoxSum + kFragmentBox, or kFragmentTexture;
//   - a batch (accumulateBatch(), box filter): kBatchVertexShader, each model's coverage triangles,
//     with kBatchFragmentHead + kPolarCellAt + kPolarCellFragment + kBoxSum + kBatchFragmentBox;
//   - a batch clamped after every model as one dispatch (GlBatchKernel::kCompute):
//     kBatchComputeHead + kPolarCellAt + kBoxSum + kBatchComputeMain.

namespace tessera::gl {

// A full-screen triangle; the fragment shader does the work per cell.
inline constexpr const char* kVertexShader = R"glsl(#version 330 core
void main() {
  vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
  gl_Position = vec4(p, 0.0, 1.0);
}
)glsl";

// One model's uniforms.
inline constexpr const char* kFragmentUniforms = R"glsl(#version 330 core
uniform vec2 u_p0;          // FOV-frame centre of framebuffer cell (0, 0), m
uniform vec2 u_ex;          // FOV-frame step of one cell east, m
uniform vec2 u_ey;          // FOV-frame step of one cell north, m
uniform float u_half_cell;  // dx / 2, m
uniform float u_r0;         // first range, m
uniform float u_inv_dr;     // 1 / radial cell, 1/m
uniform float u_r_max;      // end of the informative cells, m
uniform float u_first;      // angle of model beam 0's centre in the FOV frame, rad
uniform float u_inc;        // signed angle step between model beams, rad
uniform float u_fov_half;   // half the field of view, edge to edge, rad
uniform int u_beams;        // beam count
uniform int u_wrap;         // 1: the beams tile a full turn (the last borders the first)
layout(location = 0) out float o_value;
)glsl";

// The centre of target cell `cell` in the field-of-view frame (x axis on the middle of
// the field of view, so theta in ]-pi, pi] needs no wrapping), and the test that makes
// cells outside the field of view or the informative ring exactly 0 (false).
inline constexpr const char* kPolarCellAt = R"glsl(
bool PolarCellAt(vec2 cell, vec2 p0, vec2 ex, vec2 ey, float half_cell, float r0, float r_max, float fov_half,
                 int wrap, out vec2 p, out float rho, out float theta) {
  p = p0 + cell.x * ex + cell.y * ey;
  rho = length(p);
  theta = rho > 0.0 ? atan(p.y, p.x) : 0.0;
  float reach = half_cell * 1.41421356;  // centre to corner
  if (rho - reach >= r_max || rho + reach <= r0) return false;
  if (wrap == 0 && rho > reach && abs(theta) - asin(reach / rho) >= fov_half) return false;
  return true;
}
)glsl";

// The same for the fragment being shaded.
inline constexpr const char* kPolarCellFragment = R"glsl(
bool PolarCell(vec2 p0, vec2 ex, vec2 ey, float half_cell, float r0, float r_max, float fov_half, int wrap,
               out vec2 p, out float rho, out float theta) {
  return PolarCellAt(gl_FragCoord.xy - 0.5, p0, ex, ey, half_cell, r0, r_max, fov_half, wrap, p, rho, theta);
}
)glsl";

inline constexpr const char* kCellPolarOfUniforms = R"glsl(
bool CellPolar(out vec2 p, out float rho, out float theta) {
  return PolarCell(u_p0, u_ex, u_ey, u_half_cell, u_r0, u_r_max, u_fov_half, u_wrap, p, rho, theta);
}
)glsl";

// The paper's texture mapping (eq. 24-27): one textureGrad with the analytic Jacobian.
inline constexpr const char* kFragmentTexture = R"glsl(
uniform sampler2D u_model;  // x: radial cell, y: model beam; full mip chain
uniform vec2 u_tex_size;    // texels: (radial cells, beams)
void main() {
  vec2 p;
  float rho, theta;
  if (!CellPolar(p, rho, theta)) {
    o_value = 0.0;
    return;
  }
  float r = max(rho, 1e-6);
  vec2 er = p / r;
  vec2 et = vec2(-er.y, er.x);
  // Texel (i, j) covers radial cell i and beam j: centres at (i + 0.5, j + 0.5).
  vec2 uv = vec2((rho - u_r0) * u_inv_dr, (theta - u_first) / u_inc + 0.5) / u_tex_size;
  // eq. 27: a step d in the grid moves rho by e_r.d and theta by e_t.d / rho.
  vec2 gx = vec2(dot(er, u_ex) * u_inv_dr, dot(et, u_ex) / (r * u_inc)) / u_tex_size;
  vec2 gy = vec2(dot(er, u_ey) * u_inv_dr, dot(et, u_ey) / (r * u_inc)) / u_tex_size;
  o_value = textureGrad(u_model, uv, gx, gy).r;
}
)glsl";

// One model's cumulative sums: per model beam (row), C[k] = sum of its first k cells.
inline constexpr const char* kCumOfModel = R"glsl(
uniform sampler2D u_cum;
float CumTexel(int row, int k) { return texelFetch(u_cum, ivec2(k, row), 0).r; }
)glsl";

// The footprint box filter (as CpuWarp): angular overlap of [b - hb, b + hb] with each
// beam's [j - ha, j + ha], times the exact radial integral from the cumulative sums,
// read through CumTexel(row, k), k = 0..last, defined before it.
inline constexpr const char* kBoxSum = R"glsl(
float Cum(int row, float x, int last) {
  x = clamp(x, 0.0, float(last));
  int k = min(int(x), last - 1);
  float c0 = CumTexel(row, k);
  float c1 = CumTexel(row, k + 1);
  return c0 + (x - float(k)) * (c1 - c0);
}
// hu: half a cell in radial cells; ha: half a beam's footprint in angle steps (<= 0.5).
float BoxSum(float rho, float theta, float half_cell, float r0, float inv_dr, float first, float inc, float inc_abs,
             float hu, float ha, int beams, int wrap, int last) {
  float u = (rho - r0) * inv_dr;
  float b = (theta - first) / inc;  // model beam coordinate: beam j centred at j
  float hb = half_cell / (max(rho, 0.5 * half_cell) * inc_abs);
  int j0 = int(ceil(b - hb - ha));
  int j1 = min(int(floor(b + hb + ha)), j0 + 1023);
  float sum = 0.0;
  for (int j = j0; j <= j1; ++j) {
    float w = min(b + hb, float(j) + ha) - max(b - hb, float(j) - ha);
    if (w <= 0.0) continue;
    int row = j;
    if (wrap != 0) {
      row = j % beams;
      if (row < 0) row += beams;
    } else if (j < 0 || j >= beams) {
      continue;
    }
    sum += w * (Cum(row, u + hu, last) - Cum(row, u - hu, last));
  }
  return sum / (2.0 * hb * 2.0 * hu);
}
)glsl";

inline constexpr const char* kFragmentBox = R"glsl(
uniform int u_cum_last;
uniform float u_hu;
uniform float u_ha;
uniform float u_inc_abs;
void main() {
  vec2 p;
  float rho, theta;
  if (!CellPolar(p, rho, theta)) {
    o_value = 0.0;
    return;
  }
  o_value = BoxSum(rho, theta, u_half_cell, u_r0, u_inv_dr, u_first, u_inc, u_inc_abs, u_hu, u_ha, u_beams, u_wrap,
                   u_cum_last);
}
)glsl";

// Batches (GlWarp::accumulateBatch, box filter): one draw of every model's coverage
// triangles (fusion/ModelCoverage.h), tagged with its index, the models' cumulative sums in the layers of one
// texture array and their parameters in one uniform block, kBatchVec4 vec4 a model
// (the values of the one-model uniforms):
//   [0] p0.xy, ex.xy   [1] ey.xy, half_cell, r0   [2] inv_dr, r_max, first, inc
//   [3] fov_half, hu, ha, inc_abs   [4] its bounding box: grid cells x0, y0, x1, y1 (the dispatch's)
//   [5] beams, wrap, cum_last, 0 (small integers, exact in float)
// Blending adds the triangles in vertex order, which is model order.
inline constexpr int kBatchVec4 = 6;
inline constexpr int kBatchMaxModels = 64;  // 64 x 6 x 16 B = 6 KiB, within GL's 16 KiB minimum block

// The vertex shader reads the model's parameters and hands them on as flat varyings:
// read per fragment from the uniform block by the (per-primitive) model index, they cost
// a gather per fragment on a software renderer. The triangles are each model's coverage
// (fusion/ModelCoverage.h) in grid pixels, tagged with the model's index in the block.
inline constexpr const char* kBatchVertexShader = R"glsl(#version 330 core
layout(std140) uniform Models { vec4 u_m[64 * 6]; };
uniform vec2 u_grid_size;  // cells
layout(location = 0) in vec2 a_pos;   // grid pixels
layout(location = 1) in int a_model;  // index in Models
flat out vec4 v_a, v_b, v_c, v_d;
flat out ivec4 v_e;  // beams, wrap, cum_last, model
void main() {
  int model = a_model;
  int base = model * 6;
  gl_Position = vec4(a_pos / u_grid_size * 2.0 - 1.0, 0.0, 1.0);
  v_a = u_m[base];
  v_b = u_m[base + 1];
  v_c = u_m[base + 2];
  v_d = u_m[base + 3];
  vec4 e = u_m[base + 5];
  v_e = ivec4(int(e.x), int(e.y), int(e.z), model);
}
)glsl";

inline constexpr const char* kBatchFragmentHead = R"glsl(#version 330 core
uniform sampler2DArray u_cum;  // layer i: model i's C[k] per beam (row)
flat in vec4 v_a, v_b, v_c, v_d;
flat in ivec4 v_e;
layout(location = 0) out float o_value;
float CumTexel(int row, int k) { return texelFetch(u_cum, ivec3(k, row, v_e.w), 0).r; }
)glsl";

inline constexpr const char* kBatchFragmentBox = R"glsl(
void main() {
  vec2 p;
  float rho, theta;
  if (!PolarCell(v_a.xy, v_a.zw, v_b.xy, v_b.z, v_b.w, v_c.y, v_d.x, v_e.y, p, rho, theta)) {
    o_value = 0.0;
    return;
  }
  o_value = BoxSum(rho, theta, v_b.z, v_b.w, v_c.x, v_c.z, v_c.w, v_d.w, v_d.y, v_d.z, v_e.x, v_e.y, v_e.z);
}
)glsl";

// Batches clamped after every model as one compute dispatch (GlBatchKernel::kCompute,
// GL 4.3): one invocation a grid cell of the batch's quads, which loads the cell once,
// adds each model whose quad holds it in order, clamping after each as the blending
// units do with GL_MIN and GL_MAX, and stores it once. The models' parameters and sums
// are the draw's (Models, u_cum); each model's value is kBatchFragmentBox's,
// term for term.
inline constexpr const char* kBatchComputeHead = R"glsl(#version 430 core
layout(local_size_x = 8, local_size_y = 8) in;
layout(r32f, binding = 0) uniform image2D u_grid;
layout(std140) uniform Models { vec4 u_m[64 * 6]; };
uniform sampler2DArray u_cum;
uniform ivec2 u_origin;  // grid cell of invocation (0, 0)
uniform ivec2 u_size;    // cells covered by the dispatch
uniform int u_models;
uniform float u_clamp;
int g_model;  // the model whose sums CumTexel reads
float CumTexel(int row, int k) { return texelFetch(u_cum, ivec3(k, row, g_model), 0).r; }
)glsl";

inline constexpr const char* kBatchComputeMain = R"glsl(
void main() {
  ivec2 at = ivec2(gl_GlobalInvocationID.xy);
  if (at.x >= u_size.x || at.y >= u_size.y) return;
  ivec2 cell = u_origin + at;
  vec2 c = vec2(cell);
  float v = imageLoad(u_grid, cell).r;
  bool touched = false;
  for (int i = 0; i < u_models; ++i) {
    int base = i * 6;
    vec4 q = u_m[base + 4];
    if (c.x < q.x || c.x >= q.z || c.y < q.y || c.y >= q.w) continue;
    vec4 a = u_m[base], b = u_m[base + 1], m = u_m[base + 2], d = u_m[base + 3], e = u_m[base + 5];
    g_model = i;
    vec2 p;
    float rho, theta;
    float value = 0.0;
    if (PolarCellAt(c, a.xy, a.zw, b.xy, b.z, b.w, m.y, d.x, int(e.y), p, rho, theta))
      value = BoxSum(rho, theta, b.z, b.w, m.x, m.z, m.w, d.w, d.y, d.z, int(e.x), int(e.y), int(e.z));
    v = max(min(v + value, u_clamp), -u_clamp);
    touched = true;
  }
  if (touched) imageStore(u_grid, cell, vec4(v, 0.0, 0.0, 0.0));
}
)glsl";

// The clamp after a model (GlGridClamp::kPerModel): a constant, drawn over the model's
// cells with GL_MIN (+clamp), then GL_MAX (-clamp): min(max(x, -c), c) as the CPU's
// WorldGrid::addRuns, in the blending units.
inline constexpr const char* kFragmentConstant = R"glsl(#version 330 core
uniform float u_value;
layout(location = 0) out float o_value;
void main() { o_value = u_value; }
)glsl";

}  // namespace tessera::gl
