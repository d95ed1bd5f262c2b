#pragma once
// GlWarp's GLSL: a full-screen triangle, and per cell one of two fragment shaders, each
// appended to the common part (kFragmentCommon + kFragmentBox or kFragmentTexture).

namespace tessera::gl {

// A full-screen triangle; the fragment shader does the work per cell.
inline constexpr const char* kVertexShader = R"glsl(#version 330 core
void main() {
  vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
  gl_Position = vec4(p, 0.0, 1.0);
}
)glsl";

// What both filters share: the cell centre in the field-of-view frame (x axis on the
// middle of the field of view, so theta in ]-pi, pi] needs no wrapping) and the test
// that makes cells outside the field of view or the informative ring exactly 0.
inline constexpr const char* kFragmentCommon = R"glsl(#version 330 core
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

bool CellPolar(out vec2 p, out float rho, out float theta) {
  vec2 cell = gl_FragCoord.xy - 0.5;
  p = u_p0 + cell.x * u_ex + cell.y * u_ey;
  rho = length(p);
  theta = rho > 0.0 ? atan(p.y, p.x) : 0.0;
  float reach = u_half_cell * 1.41421356;  // centre to corner
  if (rho - reach >= u_r_max || rho + reach <= u_r0) return false;
  if (u_wrap == 0 && rho > reach && abs(theta) - asin(reach / rho) >= u_fov_half) return false;
  return true;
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

// The footprint box filter (as CpuWarp): angular overlap of [b - hb, b + hb] with each
// beam's [j - ha, j + ha], times the exact radial integral from cumulative sums.
inline constexpr const char* kFragmentBox = R"glsl(
uniform sampler2D u_cum;   // per model beam (row): C[k] = sum of its first k cells, k = 0..u_cum_last
uniform int u_cum_last;
uniform float u_hu;        // half a cell, in radial cells
uniform float u_ha;        // half a beam's footprint, in angle steps (<= 0.5)
uniform float u_inc_abs;
float Cum(int j, float x) {
  x = clamp(x, 0.0, float(u_cum_last));
  int k = min(int(x), u_cum_last - 1);
  float c0 = texelFetch(u_cum, ivec2(k, j), 0).r;
  float c1 = texelFetch(u_cum, ivec2(k + 1, j), 0).r;
  return c0 + (x - float(k)) * (c1 - c0);
}
void main() {
  vec2 p;
  float rho, theta;
  if (!CellPolar(p, rho, theta)) {
    o_value = 0.0;
    return;
  }
  float u = (rho - u_r0) * u_inv_dr;
  float b = (theta - u_first) / u_inc;  // model beam coordinate: beam j centred at j
  float hb = u_half_cell / (max(rho, 0.5 * u_half_cell) * u_inc_abs);
  int j0 = int(ceil(b - hb - u_ha));
  int j1 = min(int(floor(b + hb + u_ha)), j0 + 1023);
  float sum = 0.0;
  for (int j = j0; j <= j1; ++j) {
    float w = min(b + hb, float(j) + u_ha) - max(b - hb, float(j) - u_ha);
    if (w <= 0.0) continue;
    int row = j;
    if (u_wrap != 0) {
      row = j % u_beams;
      if (row < 0) row += u_beams;
    } else if (j < 0 || j >= u_beams) {
      continue;
    }
    sum += w * (Cum(row, u + u_hu) - Cum(row, u - u_hu));
  }
  o_value = sum / (2.0 * hb * 2.0 * u_hu);
}
)glsl";

}  // namespace tessera::gl
