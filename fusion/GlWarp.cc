#include "fusion/GlWarp.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "fusion/gl/GlName.h"
#include "fusion/gl/GlProgram.h"
#include "fusion/gl/GlWarpShaders.h"

namespace tessera {
namespace {

using gl::GlCheck;
using gl::GlName;
using gl::MakeFramebuffer;
using gl::MakeTexture;
using gl::MakeVertexArray;

// GL_EXT_texture_filter_anisotropic / GL 4.6 (same values).
constexpr GLenum kTextureMaxAnisotropy = 0x84FE;
constexpr GLenum kMaxTextureMaxAnisotropy = 0x84FF;

// World cells that the sector (apex at the sensor, directions mid +- half_fov in the
// world frame, radius range_m) can touch, with a cell of margin. (Written here rather
// than taken from ModelFootprint, whose axis test ignores the sensor's yaw.)
CellBounds SectorBounds(const Pose2& T_world_sensor, double mid_rad, double half_fov_rad, double range_m,
                        double cell_m) {
  const double cx = T_world_sensor.x_m, cy = T_world_sensor.y_m;
  double min_x = cx, max_x = cx, min_y = cy, max_y = cy;
  auto take = [&](double a) {
    const double x = cx + range_m * std::cos(a), y = cy + range_m * std::sin(a);
    min_x = std::min(min_x, x), max_x = std::max(max_x, x), min_y = std::min(min_y, y), max_y = std::max(max_y, y);
  };
  const double lo = T_world_sensor.yaw_rad + mid_rad - half_fov_rad, hi = T_world_sensor.yaw_rad + mid_rad + half_fov_rad;
  if (hi - lo >= 2.0 * M_PI) {
    for (int k = 0; k < 4; ++k) take(k * M_PI / 2);
  } else {
    take(lo);
    take(hi);
    // World axis directions inside the sector are extremes too.
    for (int k = static_cast<int>(std::ceil(lo / (M_PI / 2))); k * (M_PI / 2) <= hi; ++k) take(k * M_PI / 2);
  }
  return {static_cast<int64_t>(std::floor(min_x / cell_m)) - 1, static_cast<int64_t>(std::floor(min_y / cell_m)) - 1,
          static_cast<int64_t>(std::floor(max_x / cell_m)) + 2, static_cast<int64_t>(std::floor(max_y / cell_m)) + 2};
}

int NextPowerOfTwo(int n) {
  int p = 1;
  while (p < n) p *= 2;
  return p;
}

}  // namespace

Status GlWarpOptions::validate() const {
  if (!(max_anisotropy >= 1.0f) || max_anisotropy > 64.0f)
    return MakeError(ErrorKind::kInvalidArgument, "max_anisotropy must be in [1, 64]");
  if (max_tile_cells < 16 || max_tile_cells > 65536)
    return MakeError(ErrorKind::kInvalidArgument, "max_tile_cells must be in 16..65536");
  return OkStatus();
}

struct GlWarp::Gl {
  GlName program, vao;
  GLint u_p0 = -1, u_ex = -1, u_ey = -1, u_half_cell = -1, u_r0 = -1, u_inv_dr = -1, u_r_max = -1, u_first = -1,
        u_inc = -1, u_fov_half = -1, u_beams = -1, u_wrap = -1;
  GLint u_model = -1, u_tex_size = -1;                               // kTexture
  GLint u_cum = -1, u_cum_last = -1, u_hu = -1, u_ha = -1, u_inc_abs = -1;  // kBox
  GLint max_texture = 0;
  float anisotropy = 1.0f;  // applied to the model texture (1: none)

  // The model of the current draw.
  GlName model_tex;
  int tex_w = 0, tex_h = 0;  // allocated size
  int informative = 0;       // radial cells up to the last non-zero one
  std::vector<float> staging;

  // warp(): one framebuffer reused for every tile.
  GlName tile_tex, tile_fbo;
  int tile_w = 0, tile_h = 0;

  // The persistent grid.
  GlName grid_tex, grid_fbo;
  CellBounds grid_region;
  double grid_cell_m = 0.0;
};

GlWarp::GlWarp(EglContext& context, GlWarpOptions options)
    : context_(&context), options_(options), gl_(std::make_unique<Gl>()) {}

GlWarp::~GlWarp() {
  if (context_ != nullptr && context_->makeCurrent().ok()) {  // GL names are deleted in this context
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glBindTexture(GL_TEXTURE_2D, 0);
    glBindVertexArray(0);
    glUseProgram(0);
  }
  gl_.reset();
}

Expected<std::unique_ptr<GlWarp>> GlWarp::Create(EglContext& context, GlWarpOptions options) {
  if (auto s = options.validate(); !s) return s.error();
  std::unique_ptr<GlWarp> warp(new GlWarp(context, options));
  if (auto s = warp->init(); !s) return s.error();
  return warp;
}

Expected<std::unique_ptr<GlWarp>> GlWarp::Create(const EglContextOptions& context_options, GlWarpOptions options) {
  if (auto s = options.validate(); !s) return s.error();
  auto context = EglContext::Create(context_options);
  if (!context) return context.error();
  std::unique_ptr<GlWarp> warp(new GlWarp(**context, options));
  warp->owned_context_ = std::move(*context);
  if (auto s = warp->init(); !s) return s.error();
  return warp;
}

bool GlWarp::anisotropic() const { return gl_->anisotropy > 1.0f; }

Status GlWarp::init() {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  const bool box = options_.filter == GlFilter::kBox;
  auto program = gl::LinkProgram(gl::kVertexShader, std::string(gl::kFragmentCommon) + (box ? gl::kFragmentBox : gl::kFragmentTexture));
  if (!program) return program.error();
  gl.program = std::move(*program);
  const GLuint p = gl.program.get();
  auto loc = [&](const char* n) { return glGetUniformLocation(p, n); };
  gl.u_p0 = loc("u_p0"), gl.u_ex = loc("u_ex"), gl.u_ey = loc("u_ey"), gl.u_half_cell = loc("u_half_cell");
  gl.u_r0 = loc("u_r0"), gl.u_inv_dr = loc("u_inv_dr"), gl.u_r_max = loc("u_r_max"), gl.u_first = loc("u_first");
  gl.u_inc = loc("u_inc"), gl.u_fov_half = loc("u_fov_half"), gl.u_beams = loc("u_beams"), gl.u_wrap = loc("u_wrap");
  gl.u_model = loc("u_model"), gl.u_tex_size = loc("u_tex_size");
  gl.u_cum = loc("u_cum"), gl.u_cum_last = loc("u_cum_last"), gl.u_hu = loc("u_hu"), gl.u_ha = loc("u_ha");
  gl.u_inc_abs = loc("u_inc_abs");
  gl.vao = MakeVertexArray();
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &gl.max_texture);
  GLint viewport[2] = {0, 0};
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, viewport);
  gl.max_texture = std::min({gl.max_texture, viewport[0], viewport[1]});
  if (!box && options_.max_anisotropy > 1.0f &&
      (context_->hasGlExtension("GL_EXT_texture_filter_anisotropic") ||
       context_->hasGlExtension("GL_ARB_texture_filter_anisotropic"))) {
    GLfloat most = 1.0f;
    glGetFloatv(kMaxTextureMaxAnisotropy, &most);
    gl.anisotropy = std::min(options_.max_anisotropy, most);
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  return GlCheck("GlWarp setup");
}

Status GlWarp::upload(const PolarModel& model) {
  Gl& gl = *gl_;
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  int informative = 0;
  for (int b = 0; b < g.beam_count; ++b) informative = std::max(informative, model.extent(b));  // cached
  gl.informative = informative;
  if (informative == 0) return OkStatus();
  const bool box = options_.filter == GlFilter::kBox;
  // Powers of two keep reallocations rare while scans vary; the box filter's
  // cumulative sums need one texel more than there are cells.
  const int cells = std::min(rg.cell_count, NextPowerOfTwo(informative));
  const int w = box ? cells + 1 : cells, h = g.beam_count;
  if (w > gl.max_texture || h > gl.max_texture)
    return MakeError(ErrorKind::kOutOfRange, "model of " + std::to_string(w) + " x " + std::to_string(h) +
                                                 " texels exceeds the GPU's largest texture (" +
                                                 std::to_string(gl.max_texture) + ")");
  if (w != gl.tex_w || h != gl.tex_h) {
    gl.model_tex = MakeTexture();
    glBindTexture(GL_TEXTURE_2D, gl.model_tex.get());
    int levels = 1;
    if (!box)
      while ((std::max(w, h) >> levels) > 0) ++levels;
    glTexStorage2D(GL_TEXTURE_2D, levels, GL_R32F, w, h);
    const GLfloat border[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    glTexParameterfv(GL_TEXTURE_2D, GL_TEXTURE_BORDER_COLOR, border);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, box ? GL_NEAREST : GL_LINEAR_MIPMAP_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, box ? GL_NEAREST : GL_LINEAR);
    if (gl.anisotropy > 1.0f) glTexParameterf(GL_TEXTURE_2D, kTextureMaxAnisotropy, gl.anisotropy);
    gl.tex_w = w;
    gl.tex_h = h;
  }
  glBindTexture(GL_TEXTURE_2D, gl.model_tex.get());
  // A full turn wraps across the seam; otherwise beyond the outer beams is 0.
  const bool wrap = g.beam_count > 1 && g.beam_count * std::abs(g.angle_increment_rad) >= 2.0 * M_PI - 1e-9;
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, wrap ? GL_REPEAT : GL_CLAMP_TO_BORDER);
  if (box) {
    // Per beam C[k] = sum of the first k cells, k = 0..cells (summed in double).
    gl.staging.resize(static_cast<size_t>(w) * h);
    for (int b = 0; b < h; ++b) {
      const float* v = model.beam(b);
      float* c = gl.staging.data() + static_cast<size_t>(b) * w;
      double acc = 0.0;
      c[0] = 0.0f;
      for (int k = 0; k < cells; ++k) c[k + 1] = static_cast<float>(acc += v[k]);
    }
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_RED, GL_FLOAT, gl.staging.data());
  } else {
    // Straight from the model: rows are beams, the row length skips the zero tails.
    glPixelStorei(GL_UNPACK_ROW_LENGTH, rg.cell_count);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_RED, GL_FLOAT, model.beam(0));
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
    glGenerateMipmap(GL_TEXTURE_2D);
  }
  return GlCheck("model upload");
}

CellBounds GlWarp::footprint(const PolarModel& model, const Pose2& T_world_sensor, double cell_m) const {
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  const double inc_abs = g.beam_count > 1 ? std::abs(g.angle_increment_rad) : g.beam_aperture_rad;
  const double fov = (g.beam_count - 1) * inc_abs + std::min(g.beam_aperture_rad, inc_abs);
  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(g.beam_count - 1));
  return SectorBounds(T_world_sensor, mid, 0.5 * fov, rg.first_range_m + gl_->informative * rg.cell_m, cell_m);
}

void GlWarp::draw(const PolarModel& model, const Pose2& T_world_sensor, int64_t min_x, int64_t min_y, double cell_m) {
  Gl& gl = *gl_;
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  const int count = g.beam_count;
  const double inc = count > 1 ? g.angle_increment_rad : g.beam_aperture_rad;
  const double inc_abs = std::abs(inc);
  const double half_width = 0.5 * std::min(g.beam_aperture_rad, inc_abs);
  const double fov = (count - 1) * inc_abs + 2.0 * half_width;
  const bool wrap = count > 1 && count * inc_abs >= 2.0 * M_PI - 1e-9;
  // The field-of-view frame, in double on the host; the shader gets positions
  // relative to the sensor, small enough for floats.
  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(count - 1));
  const Pose2 T_fov_world = (T_world_sensor * Pose2{0.0, 0.0, mid}).inverse();
  const Eigen::Matrix2d R = T_fov_world.rotation();
  const Eigen::Vector2d p0 = R * Eigen::Vector2d((min_x + 0.5) * cell_m, (min_y + 0.5) * cell_m) + T_fov_world.translation();
  const Eigen::Vector2d ex = R.col(0) * cell_m, ey = R.col(1) * cell_m;

  glUseProgram(gl.program.get());
  glUniform2f(gl.u_p0, static_cast<float>(p0.x()), static_cast<float>(p0.y()));
  glUniform2f(gl.u_ex, static_cast<float>(ex.x()), static_cast<float>(ex.y()));
  glUniform2f(gl.u_ey, static_cast<float>(ey.x()), static_cast<float>(ey.y()));
  glUniform1f(gl.u_half_cell, static_cast<float>(0.5 * cell_m));
  glUniform1f(gl.u_r0, static_cast<float>(rg.first_range_m));
  glUniform1f(gl.u_inv_dr, static_cast<float>(1.0 / rg.cell_m));
  glUniform1f(gl.u_r_max, static_cast<float>(rg.first_range_m + gl.informative * rg.cell_m));
  glUniform1f(gl.u_first, static_cast<float>(g.first_angle_rad - mid));
  glUniform1f(gl.u_inc, static_cast<float>(inc));
  glUniform1f(gl.u_fov_half, static_cast<float>(0.5 * fov));
  glUniform1i(gl.u_beams, count);
  glUniform1i(gl.u_wrap, wrap ? 1 : 0);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, gl.model_tex.get());
  if (options_.filter == GlFilter::kBox) {
    glUniform1i(gl.u_cum, 0);
    glUniform1i(gl.u_cum_last, gl.tex_w - 1);
    glUniform1f(gl.u_hu, static_cast<float>(0.5 * cell_m / rg.cell_m));
    glUniform1f(gl.u_ha, static_cast<float>(half_width / inc_abs));
    glUniform1f(gl.u_inc_abs, static_cast<float>(inc_abs));
  } else {
    glUniform1i(gl.u_model, 0);
    glUniform2f(gl.u_tex_size, static_cast<float>(gl.tex_w), static_cast<float>(gl.tex_h));
  }
  glBindVertexArray(gl.vao.get());
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

Status GlWarp::warp(const PolarModel& model, const Pose2& T_world_sensor, GridPatch& out) {
  if (auto s = model.beams().validate(); !s) return s;
  if (auto s = model.radial().validate(); !s) return s;
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  if (!(out.cell_m > 0.0) || !std::isfinite(out.cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "patch cell_m must be finite and > 0");
  if (out.region.empty()) {
    out.values.clear();
    return OkStatus();
  }
  if (out.values.size() != static_cast<size_t>(out.width() * out.height()))
    return MakeError(ErrorKind::kInconsistent, "patch values do not match its region");
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (auto s = upload(model); !s) return s;
  if (gl.informative == 0) {
    std::fill(out.values.begin(), out.values.end(), 0.0f);
    return OkStatus();
  }
  const int64_t w = out.width(), h = out.height();
  const int tile = std::min(options_.max_tile_cells, gl.max_texture);
  const int tw = static_cast<int>(std::min<int64_t>(w, tile)), th = static_cast<int>(std::min<int64_t>(h, tile));
  if (tw > gl.tile_w || th > gl.tile_h) {
    gl.tile_w = std::max(gl.tile_w, tw);
    gl.tile_h = std::max(gl.tile_h, th);
    gl.tile_tex = MakeTexture();
    glBindTexture(GL_TEXTURE_2D, gl.tile_tex.get());
    glTexStorage2D(GL_TEXTURE_2D, 1, GL_R32F, gl.tile_w, gl.tile_h);
    gl.tile_fbo = MakeFramebuffer();
    glBindFramebuffer(GL_FRAMEBUFFER, gl.tile_fbo.get());
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, gl.tile_tex.get(), 0);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      return MakeError(ErrorKind::kEnvironment, "R32F framebuffer is not complete");
  }
  glBindFramebuffer(GL_FRAMEBUFFER, gl.tile_fbo.get());
  glDisable(GL_BLEND);
  // Only the model's footprint is drawn; the rest of each tile is cleared to 0.
  const CellBounds fp = footprint(model, T_world_sensor, out.cell_m);
  const GLfloat zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  glPixelStorei(GL_PACK_ROW_LENGTH, static_cast<GLint>(w));
  for (int64_t y0 = 0; y0 < h; y0 += th) {
    for (int64_t x0 = 0; x0 < w; x0 += tw) {
      const int cw = static_cast<int>(std::min<int64_t>(tw, w - x0)), ch = static_cast<int>(std::min<int64_t>(th, h - y0));
      const int64_t ox = out.region.min_x + x0, oy = out.region.min_y + y0;
      const int64_t sx0 = std::max<int64_t>(fp.min_x - ox, 0), sy0 = std::max<int64_t>(fp.min_y - oy, 0);
      const int64_t sx1 = std::min<int64_t>(fp.max_x - ox, cw), sy1 = std::min<int64_t>(fp.max_y - oy, ch);
      glDisable(GL_SCISSOR_TEST);
      if (sx0 > 0 || sy0 > 0 || sx1 < cw || sy1 < ch) glClearBufferfv(GL_COLOR, 0, zero);
      if (sx0 < sx1 && sy0 < sy1) {
        glViewport(0, 0, cw, ch);
        glEnable(GL_SCISSOR_TEST);
        glScissor(static_cast<GLint>(sx0), static_cast<GLint>(sy0), static_cast<GLsizei>(sx1 - sx0),
                  static_cast<GLsizei>(sy1 - sy0));
        draw(model, T_world_sensor, ox, oy, out.cell_m);
        glDisable(GL_SCISSOR_TEST);
      }
      glReadPixels(0, 0, cw, ch, GL_RED, GL_FLOAT, out.values.data() + y0 * w + x0);
    }
  }
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  return GlCheck("warp");
}

Status GlWarp::setGrid(const CellBounds& region, double cell_m) {
  if (region.empty()) return MakeError(ErrorKind::kInvalidArgument, "grid region is empty");
  if (!(cell_m > 0.0) || !std::isfinite(cell_m)) return MakeError(ErrorKind::kInvalidArgument, "grid cell_m must be > 0");
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  const int64_t w = region.max_x - region.min_x, h = region.max_y - region.min_y;
  if (w > gl.max_texture || h > gl.max_texture)
    return MakeError(ErrorKind::kOutOfRange, "grid of " + std::to_string(w) + " x " + std::to_string(h) +
                                                 " cells exceeds the GPU's largest texture (" +
                                                 std::to_string(gl.max_texture) + ")");
  gl.grid_tex = MakeTexture();
  glBindTexture(GL_TEXTURE_2D, gl.grid_tex.get());
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_R32F, static_cast<GLsizei>(w), static_cast<GLsizei>(h));
  gl.grid_fbo = MakeFramebuffer();
  glBindFramebuffer(GL_FRAMEBUFFER, gl.grid_fbo.get());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, gl.grid_tex.get(), 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    return MakeError(ErrorKind::kEnvironment, "R32F grid framebuffer is not complete");
  gl.grid_region = region;
  gl.grid_cell_m = cell_m;
  return clearGrid();
}

Status GlWarp::clearGrid() {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  glBindFramebuffer(GL_FRAMEBUFFER, gl.grid_fbo.get());
  glDisable(GL_SCISSOR_TEST);
  const GLfloat zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  glClearBufferfv(GL_COLOR, 0, zero);
  return GlCheck("grid clear");
}

Status GlWarp::accumulate(const PolarModel& model, const Pose2& T_world_sensor) {
  if (auto s = model.beams().validate(); !s) return s;
  if (auto s = model.radial().validate(); !s) return s;
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  const CellBounds& grid = gl.grid_region;
  if (auto s = upload(model); !s) return s;
  if (gl.informative == 0) return OkStatus();
  const CellBounds fp = footprint(model, T_world_sensor, gl.grid_cell_m);
  const CellBounds clip = Intersect(fp, grid);
  if (clip.empty()) return OkStatus();
  glBindFramebuffer(GL_FRAMEBUFFER, gl.grid_fbo.get());
  glViewport(0, 0, static_cast<GLsizei>(grid.max_x - grid.min_x), static_cast<GLsizei>(grid.max_y - grid.min_y));
  glEnable(GL_SCISSOR_TEST);
  glScissor(static_cast<GLint>(clip.min_x - grid.min_x), static_cast<GLint>(clip.min_y - grid.min_y),
            static_cast<GLsizei>(clip.max_x - clip.min_x), static_cast<GLsizei>(clip.max_y - clip.min_y));
  // Fusion is a sum of log-ratios (docs/models.md §1): the blending units add.
  glEnable(GL_BLEND);
  glBlendEquation(GL_FUNC_ADD);
  glBlendFunc(GL_ONE, GL_ONE);
  draw(model, T_world_sensor, grid.min_x, grid.min_y, gl.grid_cell_m);
  glDisable(GL_BLEND);
  glDisable(GL_SCISSOR_TEST);
  return GlCheck("accumulate");
}

Status GlWarp::readBack(GridPatch& out) {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  const CellBounds& grid = gl.grid_region;
  if (out.region.empty()) return OkStatus();
  if (out.region.min_x < grid.min_x || out.region.min_y < grid.min_y || out.region.max_x > grid.max_x ||
      out.region.max_y > grid.max_y)
    return MakeError(ErrorKind::kOutOfRange, "read-back region is not inside the grid");
  if (out.cell_m != gl.grid_cell_m) return MakeError(ErrorKind::kInconsistent, "read-back cell size differs from the grid's");
  if (out.values.size() != static_cast<size_t>(out.width() * out.height()))
    return MakeError(ErrorKind::kInconsistent, "patch values do not match its region");
  glBindFramebuffer(GL_FRAMEBUFFER, gl.grid_fbo.get());
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ROW_LENGTH, static_cast<GLint>(out.width()));
  glReadPixels(static_cast<GLint>(out.region.min_x - grid.min_x), static_cast<GLint>(out.region.min_y - grid.min_y),
               static_cast<GLsizei>(out.width()), static_cast<GLsizei>(out.height()), GL_RED, GL_FLOAT, out.values.data());
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  return GlCheck("read-back");
}

Status GlWarp::finish() {
  if (auto s = context_->makeCurrent(); !s) return s;
  glFinish();
  return GlCheck("glFinish");
}

}  // namespace tessera
