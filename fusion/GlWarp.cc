#include "fusion/GlWarp.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "fusion/ModelCoverage.h"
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

// The world cells the model's sector out to its informative cells can touch.
CellBounds ModelSectorBounds(const PolarModel& model, const Pose2& T_world_sensor, int informative, double cell_m) {
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  const double inc_abs = g.beam_count > 1 ? std::abs(g.angle_increment_rad) : g.beam_aperture_rad;
  const double fov = (g.beam_count - 1) * inc_abs + std::min(g.beam_aperture_rad, inc_abs);
  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(g.beam_count - 1));
  return SectorBounds(T_world_sensor, mid, 0.5 * fov, rg.first_range_m + informative * rg.cell_m, cell_m);
}

// Radial cells up to the last non-zero one, over all beams.
int InformativeCells(const PolarModel& model) {
  int informative = 0;
  for (int b = 0; b < model.beams().beam_count; ++b) informative = std::max(informative, model.extent(b));  // cached
  return informative;
}

// Per beam C[k] = sum of its first k cells, k = 0..cells (summed in double), rows of w.
void CumulativeSums(const PolarModel& model, int cells, int w, float* out) {
  for (int b = 0; b < model.beams().beam_count; ++b) {
    const float* v = model.beam(b);
    float* c = out + static_cast<size_t>(b) * w;
    double acc = 0.0;
    c[0] = 0.0f;
    for (int k = 0; k < cells; ++k) c[k + 1] = static_cast<float>(acc += v[k]);
  }
}

// What the shaders get for one model drawn into a target whose cell (0, 0) is world
// cell (min_x, min_y): computed in double on the host, positions relative to the
// sensor in the field-of-view frame (x axis on the middle of the field of view, so
// the shader's atan needs no wrapping), small enough for floats.
struct DrawParams {
  float p0[2], ex[2], ey[2];
  float half_cell, r0, inv_dr, r_max, first, inc, fov_half;
  float hu, ha, inc_abs;  // box filter
  int beams, wrap;
};

// An R32F w x h texture and the framebuffer that draws into it (the grid's, and
// moveGrid's spare), with the context current.
Status MakeGridTarget(int64_t w, int64_t h, GlName& tex, GlName& fbo) {
  tex = MakeTexture();
  glBindTexture(GL_TEXTURE_2D, tex.get());
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_R32F, static_cast<GLsizei>(w), static_cast<GLsizei>(h));
  fbo = MakeFramebuffer();
  glBindFramebuffer(GL_FRAMEBUFFER, fbo.get());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, tex.get(), 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    return MakeError(ErrorKind::kEnvironment, "R32F grid framebuffer is not complete");
  return OkStatus();
}

DrawParams DrawParamsOf(const PolarModel& model, const Pose2& T_world_sensor, int informative, int64_t min_x,
                        int64_t min_y, double cell_m) {
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  const int count = g.beam_count;
  const double inc = count > 1 ? g.angle_increment_rad : g.beam_aperture_rad;
  const double inc_abs = std::abs(inc);
  const double half_width = 0.5 * std::min(g.beam_aperture_rad, inc_abs);
  const double fov = (count - 1) * inc_abs + 2.0 * half_width;
  const double mid = 0.5 * (g.first_angle_rad + g.angleOf(count - 1));
  const Pose2 T_fov_world = (T_world_sensor * Pose2{0.0, 0.0, mid}).inverse();
  const Eigen::Matrix2d R = T_fov_world.rotation();
  const Eigen::Vector2d p0 = R * Eigen::Vector2d((min_x + 0.5) * cell_m, (min_y + 0.5) * cell_m) + T_fov_world.translation();
  const Eigen::Vector2d ex = R.col(0) * cell_m, ey = R.col(1) * cell_m;
  DrawParams d;
  d.p0[0] = static_cast<float>(p0.x()), d.p0[1] = static_cast<float>(p0.y());
  d.ex[0] = static_cast<float>(ex.x()), d.ex[1] = static_cast<float>(ex.y());
  d.ey[0] = static_cast<float>(ey.x()), d.ey[1] = static_cast<float>(ey.y());
  d.half_cell = static_cast<float>(0.5 * cell_m);
  d.r0 = static_cast<float>(rg.first_range_m);
  d.inv_dr = static_cast<float>(1.0 / rg.cell_m);
  d.r_max = static_cast<float>(rg.first_range_m + informative * rg.cell_m);
  d.first = static_cast<float>(g.first_angle_rad - mid);
  d.inc = static_cast<float>(inc);
  d.fov_half = static_cast<float>(0.5 * fov);
  d.hu = static_cast<float>(0.5 * cell_m / rg.cell_m);
  d.ha = static_cast<float>(half_width / inc_abs);
  d.inc_abs = static_cast<float>(inc_abs);
  d.beams = count;
  d.wrap = count > 1 && count * inc_abs >= 2.0 * M_PI - 1e-9 ? 1 : 0;
  return d;
}

}  // namespace

Status GlWarpOptions::validate() const {
  if (!(max_anisotropy >= 1.0f) || max_anisotropy > 64.0f)
    return MakeError(ErrorKind::kInvalidArgument, "max_anisotropy must be in [1, 64]");
  if (max_tile_cells < 16 || max_tile_cells > 65536)
    return MakeError(ErrorKind::kInvalidArgument, "max_tile_cells must be in 16..65536");
  if (!(clamp_log_odds > 0.0f) || !std::isfinite(clamp_log_odds))
    return MakeError(ErrorKind::kInvalidArgument, "clamp_log_odds must be finite and > 0");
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

  // Batches (box filter): the batch program, the models' cumulative sums as layers
  // of one array texture, their parameters in a uniform buffer, the upload's buffer.
  GlName batch_program, batch_tex, batch_ubo, batch_pbo;
  GLint u_grid_size = -1, u_batch_cum = -1;
  // The batch's triangles (fusion/ModelCoverage.h): x, y in grid pixels and the model's
  // index, per vertex; model i's are vertices [first[i], first[i] + count[i]).
  GlName batch_vao, batch_vbo;
  struct CoverageVertex {
    float x, y;
    int32_t model;
  };
  std::vector<float> coverage_xy;
  std::vector<CoverageVertex> coverage;
  // GlGridClamp::kPerModel: a constant over one model's cells (scissored full-screen
  // triangle; the batch's quad).
  GlName clamp_program, batch_clamp_program;
  GLint u_clamp_value = -1, u_batch_clamp_value = -1, u_batch_clamp_grid = -1;
  // GlBatchKernel::kCompute: the whole batch in one dispatch (0: the fragment kernel).
  GlName compute_program;
  GLint u_compute_cum = -1, u_compute_origin = -1, u_compute_size = -1, u_compute_models = -1, u_compute_clamp = -1;
  int batch_w = 0, batch_h = 0, batch_layers = 0;  // allocated size
  GLint max_layers = 0;
  std::vector<float> batch_params;

  // The pending read-back: its buffer, its fence (0: none pending), its regions.
  GlName readback_pbo;
  GLsync readback_fence = nullptr;
  std::vector<CellBounds> readback_regions;
  ~Gl() {
    if (readback_fence != nullptr) glDeleteSync(readback_fence);
  }

  // The persistent grid.
  GlName grid_tex, grid_fbo;
  GlName spare_tex, spare_fbo;  // moveGrid's target, then swapped with the grid's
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

GlBatchKernel GlWarp::batchKernel() const {
  return gl_->compute_program.get() != 0 ? GlBatchKernel::kCompute : GlBatchKernel::kFragment;
}

std::string GlWarp::description() const {
  return std::string(name()) + " on " + context_->description() + "; batches: " +
         (batchKernel() == GlBatchKernel::kCompute ? "one compute dispatch" : "three fragment draws a model");
}

Status GlWarp::init() {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  const bool box = options_.filter == GlFilter::kBox;
  const std::string one_model = std::string(gl::kFragmentUniforms) + gl::kPolarCellAt + gl::kPolarCellFragment +
                                gl::kCellPolarOfUniforms +
                                (box ? std::string(gl::kCumOfModel) + gl::kBoxSum + gl::kFragmentBox
                                     : std::string(gl::kFragmentTexture));
  auto program = gl::LinkProgram(gl::kVertexShader, one_model);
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
  {
    auto clamp = gl::LinkProgram(gl::kVertexShader, gl::kFragmentConstant);
    if (!clamp) return clamp.error();
    gl.clamp_program = std::move(*clamp);
    gl.u_clamp_value = glGetUniformLocation(gl.clamp_program.get(), "u_value");
  }
  if (box) {
    // The batch's programs read the models' parameters from uniform block binding 0.
    const auto link_batch = [](const std::string& fragment) -> Expected<GlName> {
      auto program = gl::LinkProgram(gl::kBatchVertexShader, fragment);
      if (program) glUniformBlockBinding(program->get(), glGetUniformBlockIndex(program->get(), "Models"), 0);
      return program;
    };
    auto batch = link_batch(std::string(gl::kBatchFragmentHead) + gl::kPolarCellAt + gl::kPolarCellFragment +
                            gl::kBoxSum + gl::kBatchFragmentBox);
    if (!batch) return batch.error();
    gl.batch_program = std::move(*batch);
    const GLuint bp = gl.batch_program.get();
    gl.u_grid_size = glGetUniformLocation(bp, "u_grid_size");
    gl.u_batch_cum = glGetUniformLocation(bp, "u_cum");
    auto batch_clamp = link_batch(gl::kFragmentConstant);
    if (!batch_clamp) return batch_clamp.error();
    gl.batch_clamp_program = std::move(*batch_clamp);
    const GLuint cp = gl.batch_clamp_program.get();
    gl.u_batch_clamp_value = glGetUniformLocation(cp, "u_value");
    gl.u_batch_clamp_grid = glGetUniformLocation(cp, "u_grid_size");
    gl.batch_ubo = gl::MakeBuffer();
    gl.batch_pbo = gl::MakeBuffer();
    gl.batch_vbo = gl::MakeBuffer();
    gl.batch_vao = MakeVertexArray();
    glBindVertexArray(gl.batch_vao.get());
    glBindBuffer(GL_ARRAY_BUFFER, gl.batch_vbo.get());
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(Gl::CoverageVertex), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribIPointer(1, 1, GL_INT, sizeof(Gl::CoverageVertex),
                           reinterpret_cast<const void*>(offsetof(Gl::CoverageVertex, model)));
    glBindVertexArray(0);
    glBindBuffer(GL_ARRAY_BUFFER, 0);
    glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &gl.max_layers);
    GLint major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    const bool has_compute = major > 4 || (major == 4 && minor >= 3);
    if (options_.batch_kernel == GlBatchKernel::kCompute && !has_compute)
      return MakeError(ErrorKind::kEnvironment, "the compute batch kernel needs GL 4.3; this context has " +
                                                    std::to_string(major) + "." + std::to_string(minor));
    const bool want_compute = options_.batch_kernel == GlBatchKernel::kCompute ||
                              (options_.batch_kernel == GlBatchKernel::kAuto && !context_->info().software);
    if (want_compute && has_compute) {
      auto compute = gl::LinkComputeProgram(std::string(gl::kBatchComputeHead) + gl::kPolarCellAt + gl::kBoxSum +
                                            gl::kBatchComputeMain);
      if (!compute) return compute.error();
      gl.compute_program = std::move(*compute);
      const GLuint cp = gl.compute_program.get();
      glUniformBlockBinding(cp, glGetUniformBlockIndex(cp, "Models"), 0);
      gl.u_compute_cum = glGetUniformLocation(cp, "u_cum");
      gl.u_compute_origin = glGetUniformLocation(cp, "u_origin");
      gl.u_compute_size = glGetUniformLocation(cp, "u_size");
      gl.u_compute_models = glGetUniformLocation(cp, "u_models");
      gl.u_compute_clamp = glGetUniformLocation(cp, "u_clamp");
    }
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  return GlCheck("GlWarp setup");
}

Status GlWarp::upload(const PolarModel& model) {
  Gl& gl = *gl_;
  const BeamGeometry& g = model.beams();
  const RadialGeometry& rg = model.radial();
  const int informative = InformativeCells(model);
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
    CumulativeSums(model, cells, w, gl.staging.data());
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
  return ModelSectorBounds(model, T_world_sensor, gl_->informative, cell_m);
}

void GlWarp::draw(const PolarModel& model, const Pose2& T_world_sensor, int64_t min_x, int64_t min_y, double cell_m) {
  Gl& gl = *gl_;
  const DrawParams d = DrawParamsOf(model, T_world_sensor, gl.informative, min_x, min_y, cell_m);
  glUseProgram(gl.program.get());
  glUniform2f(gl.u_p0, d.p0[0], d.p0[1]);
  glUniform2f(gl.u_ex, d.ex[0], d.ex[1]);
  glUniform2f(gl.u_ey, d.ey[0], d.ey[1]);
  glUniform1f(gl.u_half_cell, d.half_cell);
  glUniform1f(gl.u_r0, d.r0);
  glUniform1f(gl.u_inv_dr, d.inv_dr);
  glUniform1f(gl.u_r_max, d.r_max);
  glUniform1f(gl.u_first, d.first);
  glUniform1f(gl.u_inc, d.inc);
  glUniform1f(gl.u_fov_half, d.fov_half);
  glUniform1i(gl.u_beams, d.beams);
  glUniform1i(gl.u_wrap, d.wrap);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, gl.model_tex.get());
  if (options_.filter == GlFilter::kBox) {
    glUniform1i(gl.u_cum, 0);
    glUniform1i(gl.u_cum_last, gl.tex_w - 1);
    glUniform1f(gl.u_hu, d.hu);
    glUniform1f(gl.u_ha, d.ha);
    glUniform1f(gl.u_inc_abs, d.inc_abs);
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
  dropPendingReadBack();
  gl.spare_fbo.reset();  // moveGrid's, of the old size
  gl.spare_tex.reset();
  if (auto s = MakeGridTarget(w, h, gl.grid_tex, gl.grid_fbo); !s) return s;
  gl.grid_region = region;
  gl.grid_cell_m = cell_m;
  return clearGrid();
}

Status GlWarp::clearGrid() {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  dropPendingReadBack();
  glBindFramebuffer(GL_FRAMEBUFFER, gl.grid_fbo.get());
  glDisable(GL_SCISSOR_TEST);
  const GLfloat zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  glClearBufferfv(GL_COLOR, 0, zero);
  return GlCheck("grid clear");
}

Expected<CellBounds> GlWarp::accumulate(const PolarModel& model, const Pose2& T_world_sensor) {
  if (auto s = model.beams().validate(); !s) return s.error();
  if (auto s = model.radial().validate(); !s) return s.error();
  if (!T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  if (auto s = context_->makeCurrent(); !s) return s.error();
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  const CellBounds& grid = gl.grid_region;
  if (auto s = upload(model); !s) return s.error();
  if (gl.informative == 0) return CellBounds{};
  const CellBounds fp = footprint(model, T_world_sensor, gl.grid_cell_m);
  const CellBounds clip = Intersect(fp, grid);
  if (clip.empty()) return CellBounds{};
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
  if (options_.grid_clamp == GlGridClamp::kPerModel) {
    // Over the same scissor: the blending units take min(x, +c), then max(x, -c).
    glUseProgram(gl.clamp_program.get());
    glBindVertexArray(gl.vao.get());
    glBlendEquation(GL_MIN);
    glUniform1f(gl.u_clamp_value, options_.clamp_log_odds);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBlendEquation(GL_MAX);
    glUniform1f(gl.u_clamp_value, -options_.clamp_log_odds);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBlendEquation(GL_FUNC_ADD);
  }
  glDisable(GL_BLEND);
  glDisable(GL_SCISSOR_TEST);
  if (auto s = GlCheck("accumulate"); !s) return s.error();
  return clip;
}

Expected<std::vector<CellBounds>> GlWarp::accumulateBatch(std::span<const GlPosedModel> models) {
  // Every model is checked before anything is drawn: a refused batch leaves the grid as it was.
  for (const GlPosedModel& m : models) {
    if (m.model == nullptr) return MakeError(ErrorKind::kInvalidArgument, "batch holds no model");
    if (auto s = m.model->beams().validate(); !s) return s.error();
    if (auto s = m.model->radial().validate(); !s) return s.error();
    if (!m.T_world_sensor.isFinite()) return MakeError(ErrorKind::kInvalidArgument, "T_world_sensor is not finite");
  }
  if (auto s = context_->makeCurrent(); !s) return s.error();
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  std::vector<CellBounds> changed(models.size());
  if (options_.filter != GlFilter::kBox) {
    // The texture filter's mip chains are per texture: one draw a model.
    for (size_t i = 0; i < models.size(); ++i) {
      auto c = accumulate(*models[i].model, models[i].T_world_sensor);
      if (!c) return c.error();
      changed[i] = *c;
    }
    return changed;
  }
  const CellBounds& grid = gl.grid_region;
  const int64_t grid_w = grid.max_x - grid.min_x, grid_h = grid.max_y - grid.min_y;
  struct Drawn {
    size_t index;
    int cells, w, h, informative;
    CellBounds clip;
  };
  std::vector<Drawn> group;
  group.reserve(gl::kBatchMaxModels);
  size_t next = 0;
  while (next < models.size()) {
    // The next group: up to kBatchMaxModels models that touch the grid.
    group.clear();
    int W = 0, H = 0;
    size_t floats = 0;
    for (; next < models.size() && group.size() < static_cast<size_t>(gl::kBatchMaxModels); ++next) {
      const PolarModel& model = *models[next].model;
      const int informative = InformativeCells(model);
      if (informative == 0) continue;
      const CellBounds clip =
          Intersect(ModelSectorBounds(model, models[next].T_world_sensor, informative, gl.grid_cell_m), grid);
      if (clip.empty()) continue;
      // The array is as wide as its widest model anyway: no rounding up.
      const int cells = std::min(model.radial().cell_count, informative);
      const int w = cells + 1, h = model.beams().beam_count;
      if (w > gl.max_texture || h > gl.max_texture)
        return MakeError(ErrorKind::kOutOfRange, "model of " + std::to_string(w) + " x " + std::to_string(h) +
                                                     " texels exceeds the GPU's largest texture (" +
                                                     std::to_string(gl.max_texture) + ")");
      group.push_back({next, cells, w, h, informative, clip});
      changed[next] = clip;
      W = std::max(W, w), H = std::max(H, h);
      floats += static_cast<size_t>(w) * h;
    }
    if (group.empty()) continue;
    const int layers = static_cast<int>(group.size());
    if (W > gl.batch_w || H > gl.batch_h || layers > gl.batch_layers) {
      // Grown, never shrunk: widths (a power of two plus one) and layer counts in powers
      // of two keep this rare.
      gl.batch_w = std::max(gl.batch_w, W);
      gl.batch_h = std::max(gl.batch_h, H);
      gl.batch_layers = std::min(std::max(gl.batch_layers, NextPowerOfTwo(layers)), gl::kBatchMaxModels);
      if (gl.batch_layers > gl.max_layers)
        return MakeError(ErrorKind::kOutOfRange, "the GPU holds " + std::to_string(gl.max_layers) + " array layers");
      gl.batch_tex = MakeTexture();
      glBindTexture(GL_TEXTURE_2D_ARRAY, gl.batch_tex.get());
      glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_R32F, gl.batch_w, gl.batch_h, gl.batch_layers);
      glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    }
    // One upload for the group: the cumulative sums written straight into a freshly
    // orphaned pixel buffer (no wait for the draws still reading the last one), then
    // copied layer by layer on the GPU.
    glBindBuffer(GL_PIXEL_UNPACK_BUFFER, gl.batch_pbo.get());
    glBufferData(GL_PIXEL_UNPACK_BUFFER, static_cast<GLsizeiptr>(floats * sizeof(float)), nullptr, GL_STREAM_DRAW);
    auto* mapped = static_cast<float*>(glMapBufferRange(GL_PIXEL_UNPACK_BUFFER, 0,
                                                        static_cast<GLsizeiptr>(floats * sizeof(float)),
                                                        GL_MAP_WRITE_BIT | GL_MAP_INVALIDATE_BUFFER_BIT));
    if (mapped == nullptr) {
      glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
      return MakeError(ErrorKind::kEnvironment, "cannot map the batch's upload buffer");
    }
    std::vector<size_t> offsets(group.size());
    size_t at = 0;
    for (size_t i = 0; i < group.size(); ++i) {
      offsets[i] = at;
      CumulativeSums(*models[group[i].index].model, group[i].cells, group[i].w, mapped + at);
      at += static_cast<size_t>(group[i].w) * group[i].h;
    }
    if (glUnmapBuffer(GL_PIXEL_UNPACK_BUFFER) != GL_TRUE) {
      glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
      return MakeError(ErrorKind::kEnvironment, "the batch's upload buffer was lost while mapped");
    }
    glBindTexture(GL_TEXTURE_2D_ARRAY, gl.batch_tex.get());
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
    for (size_t i = 0; i < group.size(); ++i)
      glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, static_cast<GLint>(i), group[i].w, group[i].h, 1, GL_RED, GL_FLOAT,
                      reinterpret_cast<const void*>(offsets[i] * sizeof(float)));
    glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
    // The parameters, kBatchVec4 vec4 a model (fusion/gl/GlWarpShaders.h).
    gl.batch_params.assign(static_cast<size_t>(gl::kBatchMaxModels) * gl::kBatchVec4 * 4, 0.0f);
    for (size_t i = 0; i < group.size(); ++i) {
      const GlPosedModel& m = models[group[i].index];
      const DrawParams d = DrawParamsOf(*m.model, m.T_world_sensor, group[i].informative, grid.min_x, grid.min_y,
                                        gl.grid_cell_m);
      const CellBounds& c = group[i].clip;
      const float v[gl::kBatchVec4 * 4] = {d.p0[0], d.p0[1], d.ex[0], d.ex[1],
                                           d.ey[0], d.ey[1], d.half_cell, d.r0,
                                           d.inv_dr, d.r_max, d.first, d.inc,
                                           d.fov_half, d.hu, d.ha, d.inc_abs,
                                           static_cast<float>(c.min_x - grid.min_x), static_cast<float>(c.min_y - grid.min_y),
                                           static_cast<float>(c.max_x - grid.min_x), static_cast<float>(c.max_y - grid.min_y),
                                           static_cast<float>(d.beams), static_cast<float>(d.wrap),
                                           static_cast<float>(group[i].w - 1), 0.0f};
      std::copy(std::begin(v), std::end(v), gl.batch_params.begin() + static_cast<long>(i * gl::kBatchVec4 * 4));
    }
    glBindBuffer(GL_UNIFORM_BUFFER, gl.batch_ubo.get());
    glBufferData(GL_UNIFORM_BUFFER, static_cast<GLsizeiptr>(gl.batch_params.size() * sizeof(float)),
                 gl.batch_params.data(), GL_STREAM_DRAW);
    glBindBufferBase(GL_UNIFORM_BUFFER, 0, gl.batch_ubo.get());
    // The models' coverage triangles, tagged with their index (fusion/ModelCoverage.h):
    // the cells each model can change, not its bounding box, for the draws below.
    std::vector<GLint> first(group.size()), counts(group.size());
    gl.coverage.clear();
    if (options_.grid_clamp == GlGridClamp::kNone || gl.compute_program.get() == 0) {
      for (size_t i = 0; i < group.size(); ++i) {
        const GlPosedModel& m = models[group[i].index];
        gl.coverage_xy.clear();
        const int64_t n = AppendModelCoverage(*m.model, m.T_world_sensor, grid.min_x, grid.min_y, gl.grid_cell_m,
                                              gl.coverage_xy);
        first[i] = static_cast<GLint>(gl.coverage.size());
        counts[i] = static_cast<GLint>(n);
        for (int64_t v = 0; v < n; ++v)
          gl.coverage.push_back({gl.coverage_xy[static_cast<size_t>(2 * v)], gl.coverage_xy[static_cast<size_t>(2 * v + 1)],
                                 static_cast<int32_t>(i)});
      }
      glBindBuffer(GL_ARRAY_BUFFER, gl.batch_vbo.get());
      glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(gl.coverage.size() * sizeof(Gl::CoverageVertex)),
                   gl.coverage.data(), GL_STREAM_DRAW);
      glBindBuffer(GL_ARRAY_BUFFER, 0);
    }
    // The draws: each model's triangles; the blending units add.
    glBindFramebuffer(GL_FRAMEBUFFER, gl.grid_fbo.get());
    glViewport(0, 0, static_cast<GLsizei>(grid_w), static_cast<GLsizei>(grid_h));
    glDisable(GL_SCISSOR_TEST);
    glEnable(GL_BLEND);
    glBlendEquation(GL_FUNC_ADD);
    glBlendFunc(GL_ONE, GL_ONE);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D_ARRAY, gl.batch_tex.get());
    glBindVertexArray(gl.batch_vao.get());
    glUseProgram(gl.batch_program.get());
    glUniform2f(gl.u_grid_size, static_cast<float>(grid_w), static_cast<float>(grid_h));
    glUniform1i(gl.u_batch_cum, 0);
    if (options_.grid_clamp == GlGridClamp::kNone) {
      // One draw: models in order, which is draw order.
      glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(gl.coverage.size()));
    } else if (gl.compute_program.get() != 0) {
      // One dispatch over the union of the models' quads; each cell adds and clamps the
      // models that hold it, in order, between one load and one store.
      CellBounds all;
      for (const Drawn& g : group) all = Union(all, g.clip);
      glDisable(GL_BLEND);
      glUseProgram(gl.compute_program.get());
      glBindImageTexture(0, gl.grid_tex.get(), 0, GL_FALSE, 0, GL_READ_WRITE, GL_R32F);
      glUniform1i(gl.u_compute_cum, 0);
      glUniform2i(gl.u_compute_origin, static_cast<GLint>(all.min_x - grid.min_x), static_cast<GLint>(all.min_y - grid.min_y));
      const auto w = static_cast<GLint>(all.max_x - all.min_x), h = static_cast<GLint>(all.max_y - all.min_y);
      glUniform2i(gl.u_compute_size, w, h);
      glUniform1i(gl.u_compute_models, layers);
      glUniform1f(gl.u_compute_clamp, options_.clamp_log_odds);
      glDispatchCompute(static_cast<GLuint>((w + 7) / 8), static_cast<GLuint>((h + 7) / 8), 1);
      // Whatever reads or writes the grid next (a draw, a read-back, an upload) sees the stores.
      glMemoryBarrier(GL_ALL_BARRIER_BITS);
    } else {
      glUseProgram(gl.batch_clamp_program.get());
      glUniform2f(gl.u_batch_clamp_grid, static_cast<float>(grid_w), static_cast<float>(grid_h));
      for (size_t i = 0; i < group.size(); ++i) {  // a model's clamp comes before the next model
        if (counts[i] == 0) continue;
        glUseProgram(gl.batch_program.get());
        glBlendEquation(GL_FUNC_ADD);
        glDrawArrays(GL_TRIANGLES, first[i], counts[i]);
        // Over the same triangles: a cell outside them is unchanged, and already clamped.
        glUseProgram(gl.batch_clamp_program.get());
        glBlendEquation(GL_MIN);
        glUniform1f(gl.u_batch_clamp_value, options_.clamp_log_odds);
        glDrawArrays(GL_TRIANGLES, first[i], counts[i]);
        glBlendEquation(GL_MAX);
        glUniform1f(gl.u_batch_clamp_value, -options_.clamp_log_odds);
        glDrawArrays(GL_TRIANGLES, first[i], counts[i]);
      }
      glBlendEquation(GL_FUNC_ADD);
    }
    glBindVertexArray(0);
    glDisable(GL_BLEND);
    if (auto s = GlCheck("batch"); !s) return s.error();
  }
  return changed;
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

void GlWarp::dropPendingReadBack() {
  if (gl_->readback_fence != nullptr) glDeleteSync(gl_->readback_fence);
  gl_->readback_fence = nullptr;
  gl_->readback_regions.clear();
}

bool GlWarp::readBackPending() const { return gl_->readback_fence != nullptr; }

Status GlWarp::startReadBack(std::span<const CellBounds> regions) {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  if (gl.readback_fence != nullptr)
    return MakeError(ErrorKind::kInvalidArgument, "a read-back is pending: finish it first");
  const CellBounds& grid = gl.grid_region;
  size_t floats = 0;
  for (const CellBounds& r : regions) {
    if (r.empty()) continue;
    if (r.min_x < grid.min_x || r.min_y < grid.min_y || r.max_x > grid.max_x || r.max_y > grid.max_y)
      return MakeError(ErrorKind::kOutOfRange, "read-back region is not inside the grid");
    floats += static_cast<size_t>((r.max_x - r.min_x) * (r.max_y - r.min_y));
  }
  gl.readback_regions.assign(regions.begin(), regions.end());
  if (gl.readback_pbo.get() == 0) gl.readback_pbo = gl::MakeBuffer();
  glBindBuffer(GL_PIXEL_PACK_BUFFER, gl.readback_pbo.get());
  // Orphaned: the driver gives fresh storage, never waiting on the last read-back's.
  glBufferData(GL_PIXEL_PACK_BUFFER, static_cast<GLsizeiptr>(std::max<size_t>(floats, 1) * sizeof(float)), nullptr,
               GL_STREAM_READ);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, gl.grid_fbo.get());
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  size_t at = 0;
  for (const CellBounds& r : regions) {
    if (r.empty()) continue;
    const int64_t w = r.max_x - r.min_x, h = r.max_y - r.min_y;
    glPixelStorei(GL_PACK_ROW_LENGTH, static_cast<GLint>(w));
    glReadPixels(static_cast<GLint>(r.min_x - grid.min_x), static_cast<GLint>(r.min_y - grid.min_y),
                 static_cast<GLsizei>(w), static_cast<GLsizei>(h), GL_RED, GL_FLOAT,
                 reinterpret_cast<void*>(at * sizeof(float)));
    at += static_cast<size_t>(w * h);
  }
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  gl.readback_fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  glFlush();  // the fence must reach the GPU, or a wait on it in another call could hang
  if (gl.readback_fence == nullptr) return MakeError(ErrorKind::kEnvironment, "glFenceSync failed");
  return GlCheck("start read-back");
}

Expected<std::vector<GridPatch>> GlWarp::finishReadBack() {
  if (auto s = context_->makeCurrent(); !s) return s.error();
  Gl& gl = *gl_;
  if (gl.readback_fence == nullptr) return MakeError(ErrorKind::kInvalidArgument, "no read-back is pending");
  // A bounded wait: a GPU that never signals is an environment failure, not a hang.
  constexpr GLuint64 kWaitNs = 10'000'000'000ull;
  const GLenum waited = glClientWaitSync(gl.readback_fence, GL_SYNC_FLUSH_COMMANDS_BIT, kWaitNs);
  glDeleteSync(gl.readback_fence);
  gl.readback_fence = nullptr;
  if (waited != GL_ALREADY_SIGNALED && waited != GL_CONDITION_SATISFIED)
    return MakeError(ErrorKind::kEnvironment, waited == GL_TIMEOUT_EXPIRED ? "read-back: the GPU did not finish in 10 s"
                                                                           : "read-back: glClientWaitSync failed");
  std::vector<GridPatch> out(gl.readback_regions.size());
  size_t floats = 0;
  for (const CellBounds& r : gl.readback_regions)
    if (!r.empty()) floats += static_cast<size_t>((r.max_x - r.min_x) * (r.max_y - r.min_y));
  glBindBuffer(GL_PIXEL_PACK_BUFFER, gl.readback_pbo.get());
  const float* mapped = floats == 0 ? nullptr
                                    : static_cast<const float*>(glMapBufferRange(
                                          GL_PIXEL_PACK_BUFFER, 0, static_cast<GLsizeiptr>(floats * sizeof(float)),
                                          GL_MAP_READ_BIT));
  if (floats > 0 && mapped == nullptr) {
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    return MakeError(ErrorKind::kEnvironment, "read-back: cannot map the pixel buffer");
  }
  size_t at = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    out[i].reset(gl.readback_regions[i], gl.grid_cell_m);
    if (gl.readback_regions[i].empty()) continue;
    std::copy(mapped + at, mapped + at + out[i].values.size(), out[i].values.begin());
    at += out[i].values.size();
  }
  const bool intact = floats == 0 || glUnmapBuffer(GL_PIXEL_PACK_BUFFER) == GL_TRUE;
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  if (!intact) return MakeError(ErrorKind::kEnvironment, "read-back: the pixel buffer was lost while mapped");
  if (auto s = GlCheck("finish read-back"); !s) return s.error();
  return out;
}

Status GlWarp::loadGrid(const GridPatch& initial) {
  if (auto s = setGrid(initial.region, initial.cell_m); !s) return s;
  return writeCells(initial);
}

Status GlWarp::moveGrid(const CellBounds& region) {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  const CellBounds old = gl.grid_region;
  const int64_t w = old.max_x - old.min_x, h = old.max_y - old.min_y;
  if (region.max_x - region.min_x != w || region.max_y - region.min_y != h)
    return MakeError(ErrorKind::kInvalidArgument, "a grid moves to a region of its own size");
  dropPendingReadBack();
  if (gl.spare_fbo.get() == 0)
    if (auto s = MakeGridTarget(w, h, gl.spare_tex, gl.spare_fbo); !s) return s;
  glBindFramebuffer(GL_FRAMEBUFFER, gl.spare_fbo.get());
  glDisable(GL_SCISSOR_TEST);
  const GLfloat zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  glClearBufferfv(GL_COLOR, 0, zero);
  const CellBounds both = Intersect(old, region);
  if (!both.empty()) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, gl.grid_fbo.get());
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, gl.spare_fbo.get());
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    const auto sx = static_cast<GLint>(both.min_x - old.min_x), sy = static_cast<GLint>(both.min_y - old.min_y);
    const auto dx = static_cast<GLint>(both.min_x - region.min_x), dy = static_cast<GLint>(both.min_y - region.min_y);
    const auto bw = static_cast<GLint>(both.max_x - both.min_x), bh = static_cast<GLint>(both.max_y - both.min_y);
    glBlitFramebuffer(sx, sy, sx + bw, sy + bh, dx, dy, dx + bw, dy + bh, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
  }
  std::swap(gl.grid_tex, gl.spare_tex);
  std::swap(gl.grid_fbo, gl.spare_fbo);
  gl.grid_region = region;
  return GlCheck("grid move");
}

CellBounds GlWarp::gridRegion() const { return gl_->grid_fbo.get() == 0 ? CellBounds{} : gl_->grid_region; }

Expected<std::vector<CellBounds>> GlWarp::addModels(std::span<const PosedModel> models) {
  if (options_.grid_clamp != GlGridClamp::kPerModel)
    return MakeError(ErrorKind::kInvalidArgument, "a resident grid clamps after every model: GlGridClamp::kPerModel");
  return accumulateBatch(models);
}

Status GlWarp::writeCells(const GridPatch& values) {
  if (auto s = context_->makeCurrent(); !s) return s;
  Gl& gl = *gl_;
  if (gl.grid_fbo.get() == 0) return MakeError(ErrorKind::kInvalidArgument, "no grid: call setGrid first");
  const CellBounds& grid = gl.grid_region;
  const CellBounds& r = values.region;
  if (r.empty()) return OkStatus();
  if (r.min_x < grid.min_x || r.min_y < grid.min_y || r.max_x > grid.max_x || r.max_y > grid.max_y)
    return MakeError(ErrorKind::kOutOfRange, "written region is not inside the grid");
  if (values.cell_m != gl.grid_cell_m) return MakeError(ErrorKind::kInconsistent, "written cell size differs from the grid's");
  if (values.values.size() != static_cast<size_t>(values.width() * values.height()))
    return MakeError(ErrorKind::kInconsistent, "patch values do not match its region");
  // Behind the draws so far, like any other command on the texture.
  glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
  glBindTexture(GL_TEXTURE_2D, gl.grid_tex.get());
  glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(values.width()));
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexSubImage2D(GL_TEXTURE_2D, 0, static_cast<GLint>(r.min_x - grid.min_x), static_cast<GLint>(r.min_y - grid.min_y),
                  static_cast<GLsizei>(values.width()), static_cast<GLsizei>(values.height()), GL_RED, GL_FLOAT,
                  values.values.data());
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  return GlCheck("grid write");
}

Expected<std::vector<GridPatch>> GlWarp::readCells(std::span<const CellBounds> regions) {
  if (gl_->readback_fence != nullptr) return MakeError(ErrorKind::kInvalidArgument, "a read-back is pending");
  if (auto s = startReadBack(regions); !s) return s.error();
  return finishReadBack();
}

Status GlWarp::finish() {
  if (auto s = context_->makeCurrent(); !s) return s;
  glFinish();
  return GlCheck("glFinish");
}

}  // namespace tessera
