// One rank's right-hand side with its halo (mpi_distributed_rhs.hpp, docs/parallel.md).
#include "parallel/mpi_distributed_rhs.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>
#include <stdexcept>

#include "parallel/state_rows.hpp"
#include "spmode/kernels/kernels.hpp"

namespace spmode::parallel {

namespace {

// SPM without the resistivity switch runs in two stages (the ghosts' derived records
// from their owners between its per-particle and its force pass).
bool two_stages(const PhysicsOptions& p) { return p.scheme == Scheme::spm && !(p.resistivity && p.resistivity_switch); }

// With one stage, how many kernel supports the ghosts must reach beyond the own
// particles: an own particle's pair terms read a neighbour's density (1 support away),
// whose sum reads its neighbours (2). A pass between the density and the forces that
// reads the neighbours' densities adds one: the resistivity switch's |grad B| (B =
// (B/rho) rho of each neighbour), GSPM's gradients for its interpolation and Riemann
// states (3).
double one_stage_hops(const PhysicsOptions& p) { return two_stages(p) ? 2.0 : 3.0; }

// The second stage's point-to-point messages (overlap).
constexpr int kRecordTag = 23;

// Extra margin, as a fraction of the needed reach, so the halo is kept for several steps
// (a quarter gave twice the rebuilds and a slower run of Orszag-Tang at 128^2 on 2 ranks).
// Two stages reach one support: a whole one of skin, the length the one-stage SPM halo
// has (half of one gave 25 halo rebuilds instead of 14 in Orszag-Tang at 256^2 on 2
// ranks, for 4 % fewer ghosts, and no faster run: docs/parallel.md, "Halo").
constexpr double kHaloSkin = 0.5;
constexpr double kTwoStageSkin = 1.0;

std::vector<int> scaled(std::vector<int> counts, std::size_t w) {
  for (int& c : counts) c *= static_cast<int>(w);
  return counts;
}

std::vector<int> displacements(const std::vector<int>& counts) {
  std::vector<int> d(counts.size(), 0);
  for (std::size_t r = 1; r < counts.size(); ++r) d[r] = d[r - 1] + counts[r - 1];
  return d;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

DistributedRhs::DistributedRhs(MPI_Comm comm, const SchemeSetup& global, const std::vector<double>& y,
                               std::vector<std::size_t> ids, std::shared_ptr<HaloStats> stats, bool overlap)
    : comm_(comm),
      setup_(global),
      two_stage_(two_stages(global.physics)),
      overlap_(overlap && two_stage_),
      ids_(std::move(ids)),
      stats_(std::move(stats)) {
  // max_stress's sigma is reduced over the ranks between SPM's two stages; the one stage
  // of the resistivity switch has no place for it (a scheme would take its own maximum;
  // GSPM refuses a stress fix itself).
  if (!two_stage_ && global.physics.scheme == Scheme::spm && global.physics.stress_fix == StressFix::max_stress)
    throw std::invalid_argument("physics.stress_fix = \"max_stress\" with physics.resistivity_switch = true is not "
                                "available on MPI ranks (docs/parallel.md, \"Not done\")");
  stats_->stages = two_stage_ ? 2 : 1;
  stats_->overlap = overlap_;
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  validate_setup(global);
  mean_h0_ = mean_h0(global);
  support_ = kernel_support(global.physics.kernel);
  setup_.masses.clear();
  setup_.h0.clear();
  const StateLayout G = layout_for(global);
  layout_ = G;
  layout_.n = ids_.size();
  for (std::size_t a : ids_) {
    masses_.push_back(global.masses[a]);
    h0_.push_back(global.h0[a]);
  }
  h_ = h0_;
  std::vector<double> own(layout_.size());
  std::vector<double> row(row_width(G));
  for (std::size_t k = 0; k < ids_.size(); ++k) {
    copy_row(G, y.data(), ids_[k], row.data());
    put_row(layout_, row.data(), k, own.data());
  }
  set_key_range(own.data());
  build_halo(own.data());
}

void DistributedRhs::reassign(std::vector<std::size_t> ids, std::vector<double> masses, std::vector<double> h0,
                              std::vector<double> h, const double* y) {
  ids_ = std::move(ids);
  masses_ = std::move(masses);
  h0_ = std::move(h0);
  h_ = std::move(h);
  layout_.n = ids_.size();
  set_key_range(y);
  build_halo(y);
}

// The range of the own particles' Morton keys: the rank's run of the curve at the split.
void DistributedRhs::set_key_range(const double* y) {
  const std::vector<std::uint64_t> keys = morton_keys(setup_, {y, layout_.n * static_cast<std::size_t>(layout_.dim)});
  key_lo_ = keys.empty() ? 0 : *std::min_element(keys.begin(), keys.end());
  key_hi_ = keys.empty() ? 0 : *std::max_element(keys.begin(), keys.end());
}

// The share of all particles (every rank's) whose keys left their rank's range.
double DistributedRhs::global_misplaced(const double* y) const {
  const std::vector<std::uint64_t> keys = morton_keys(setup_, {y, layout_.n * static_cast<std::size_t>(layout_.dim)});
  double v[2] = {0.0, double(layout_.n)};  // misplaced, particles
  for (std::uint64_t k : keys) v[0] += (k < key_lo_ || k > key_hi_) ? 1.0 : 0.0;
  MPI_Allreduce(MPI_IN_PLACE, v, 2, MPI_DOUBLE, MPI_SUM, comm_);
  return v[0] / v[1];
}

double DistributedRhs::local_h_max() const {
  double m = 0.0;
  for (double h : h_) m = std::max(m, h);
  return m;
}

// The ghosts of every rank for the own positions of y: the own particles within the
// margin of each other rank's box go there, with their global index, mass and h.
void DistributedRhs::build_halo(const double* y) {
  const auto t0 = std::chrono::steady_clock::now();
  const int D = layout_.dim;
  const std::size_t n = layout_.n;
  double h_max = local_h_max();
  MPI_Allreduce(MPI_IN_PLACE, &h_max, 1, MPI_DOUBLE, MPI_MAX, comm_);
  margin_ = halo_hops() * support_ * h_max * (1.0 + (two_stage_ ? kTwoStageSkin : kHaloSkin));
  const DomainBox mine = bounding_box(setup_, {y, n * D});
  std::vector<DomainBox> boxes(static_cast<std::size_t>(size_));
  MPI_Allgather(&mine, sizeof(DomainBox), MPI_BYTE, boxes.data(), sizeof(DomainBox), MPI_BYTE, comm_);
  send_.assign(static_cast<std::size_t>(size_), {});
  send_counts_.assign(static_cast<std::size_t>(size_), 0);
  for (int r = 0; r < size_; ++r) {
    if (r == rank_) continue;
    for (std::size_t a = 0; a < n; ++a)
      if (near_box(setup_, y + a * D, boxes[static_cast<std::size_t>(r)], margin_)) send_[static_cast<std::size_t>(r)].push_back(a);
    send_counts_[static_cast<std::size_t>(r)] = static_cast<int>(send_[static_cast<std::size_t>(r)].size());
  }
  recv_counts_.assign(static_cast<std::size_t>(size_), 0);
  MPI_Alltoall(send_counts_.data(), 1, MPI_INT, recv_counts_.data(), 1, MPI_INT, comm_);
  send_displs_ = displacements(send_counts_);
  recv_displs_ = displacements(recv_counts_);
  const std::size_t ghosts = static_cast<std::size_t>(std::accumulate(recv_counts_.begin(), recv_counts_.end(), 0));
  // Index, mass and h (fixed h: h0; variable h: the last h, the solver's first guess).
  std::vector<double> out, in(3 * ghosts);
  for (const auto& list : send_)
    for (std::size_t a : list)
      out.insert(out.end(), {double(ids_[a]), masses_[a], setup_.physics.fixed_h ? h0_[a] : h_[a]});
  alltoallv(out.data(), in.data(), 3);
  // The scheme's particles: own and ghosts in ascending global index, as in the serial run.
  struct Entry { std::size_t id; bool ghost; std::size_t k; };
  std::vector<Entry> all;
  for (std::size_t k = 0; k < n; ++k) all.push_back({ids_[k], false, k});
  for (std::size_t g = 0; g < ghosts; ++g) all.push_back({static_cast<std::size_t>(in[3 * g]), true, g});
  std::sort(all.begin(), all.end(), [](const Entry& a, const Entry& b) { return a.id < b.id; });
  SchemeSetup inner = setup_;
  slot_of_own_.assign(n, 0);
  slot_of_ghost_.assign(ghosts, 0);
  // Only the own particles' forces: the ghosts are neighbours (their results are dropped).
  inner.active.assign(all.size(), 0);
  for (std::size_t s = 0; s < all.size(); ++s) {
    const Entry& e = all[s];
    (e.ghost ? slot_of_ghost_ : slot_of_own_)[e.k] = s;
    inner.active[s] = e.ghost ? 0 : 1;
    inner.masses.push_back(e.ghost ? in[3 * e.k + 1] : masses_[e.k]);
    inner.h0.push_back(e.ghost ? in[3 * e.k + 2] : (setup_.physics.fixed_h ? h0_[e.k] : h_[e.k]));
  }
  // The same neighbour skin as the serial run's (a length: skin_fraction * support * mean h0).
  inner.skin_fraction = setup_.skin_fraction * mean_h0_ / mean_h0(inner);
  if (inner_) {
    const NeighbourWork w = inner_->neighbour_work();
    past_work_.builds += w.builds;
    past_work_.build_seconds += w.build_seconds;
  }
  inner_.reset();  // freed first, so that the new scheme's arrays take its place in the heap
  if (two_stage_) {
    SpmOptions options;
    options.two_stage = true;
    std::unique_ptr<SpmRhs> spm = make_spm(inner, options);
    spm->set_halo_hook(this);
    inner_ = std::move(spm);
  } else {
    inner_ = make_rhs(inner);
  }
  inner_layout_ = inner_->layout();
  inner_y_.assign(inner_layout_.size(), 0.0);
  inner_ydot_.assign(inner_layout_.size(), 0.0);
  x_built_.assign(y, y + n * D);
  moved_ = 0.0;
  misplaced_ = global_misplaced(y);
  ++stats_->rebuilds;
  stats_->rebuild_seconds += seconds_since(t0);
  stats_->owned = n;
  stats_->ghosts = ghosts;
}

// Rows of w doubles to and from every rank by the halo's counts.
void DistributedRhs::alltoallv(const double* out, double* in, std::size_t w) const {
  const std::vector<int> sc = scaled(send_counts_, w), rc = scaled(recv_counts_, w);
  const std::vector<int> sd = scaled(send_displs_, w), rd = scaled(recv_displs_, w);
  MPI_Alltoallv(out, sc.data(), sd.data(), MPI_DOUBLE, in, rc.data(), rd.data(), MPI_DOUBLE, comm_);
}

// Whether the halo still holds every particle within halo_hops supports of an own one:
// each particle has moved at most moved_ since the build, so a pair within reach R now
// was within R + 2 moved_ then (the triangle inequality, as the neighbour skin's rule (S)
// in neighbours.hpp); the margin must cover that for the largest h anywhere.
bool DistributedRhs::covers(double h_max) const {
  return 2.0 * moved_ + halo_hops() * support_ * h_max <= margin_;
}

// How many kernel supports the ghosts must reach beyond the own particles. Two stages:
// one, for the own particles' density sums and force pairs (the neighbours' densities and
// state come from their owners, whose own neighbours are their ghosts).
double DistributedRhs::halo_hops() const { return two_stage_ ? 1.0 : one_stage_hops(setup_.physics); }

// covers() for the own positions of y and the last h, both over all ranks (moved_ kept
// for the check after the evaluation, with its new h).
bool DistributedRhs::halo_covers(const double* y) {
  const auto t0 = std::chrono::steady_clock::now();
  const int D = layout_.dim;
  double worst[2] = {0.0, local_h_max()};  // max displacement, max h
  for (std::size_t a = 0; a < layout_.n; ++a) {
    double r2 = 0.0;
    for (int d = 0; d < D; ++d) {
      double dx = y[a * D + d] - x_built_[a * D + d];
      if (setup_.periodic[d]) {
        const double len = setup_.box_max[d] - setup_.box_min[d];
        dx -= len * std::round(dx / len);
      }
      r2 += dx * dx;
    }
    worst[0] = std::max(worst[0], std::sqrt(r2));
  }
  MPI_Allreduce(MPI_IN_PLACE, worst, 2, MPI_DOUBLE, MPI_MAX, comm_);
  stats_->sync_seconds += seconds_since(t0);
  moved_ = worst[0];
  return covers(worst[1]);
}

// The scheme's state: the own rows of y and the ghosts' rows from their ranks (two
// stages: the first stage).
void DistributedRhs::exchange(const double* y) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t W = row_width(layout_);
  send_buf_.resize(W * static_cast<std::size_t>(std::accumulate(send_counts_.begin(), send_counts_.end(), 0)));
  double* out = send_buf_.data();
  for (const auto& list : send_)
    for (std::size_t a : list) copy_row(layout_, y, a, out), out += W;
  recv_buf_.resize(W * slot_of_ghost_.size());
  alltoallv(send_buf_.data(), recv_buf_.data(), W);
  std::vector<double> row(W);
  for (std::size_t k = 0; k < layout_.n; ++k) {
    copy_row(layout_, y, k, row.data());
    put_row(inner_layout_, row.data(), slot_of_own_[k], inner_y_.data());
  }
  for (std::size_t g = 0; g < slot_of_ghost_.size(); ++g)
    put_row(inner_layout_, recv_buf_.data() + g * W, slot_of_ghost_[g], inner_y_.data());
  ++stats_->exchanges;
  stats_->bytes_received += double(recv_buf_.size() * sizeof(double));
  stats_->exchange_seconds += seconds_since(t0);
}

// max_stress's sigma: the own particles' largest tensile stress, the largest over the
// ranks (max is exact: the serial run's sigma, bit for bit).
double DistributedRhs::max_stress(double own_tensile) {
  const auto t0 = std::chrono::steady_clock::now();
  double sigma = own_tensile;
  MPI_Allreduce(MPI_IN_PLACE, &sigma, 1, MPI_DOUBLE, MPI_MAX, comm_);
  stress_reduced_ = true;
  stats_->sync_seconds += seconds_since(t0);
  return sigma;
}

// The second stage's start: the own particles' derived records (h, rho, Omega) to the
// ranks that hold them as ghosts (blocking, or posted with overlap).
int DistributedRhs::begin(const SpmRhs& scheme) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t W = scheme.derived_width();
  record_out_.resize(W * static_cast<std::size_t>(std::accumulate(send_counts_.begin(), send_counts_.end(), 0)));
  double* out = record_out_.data();
  for (const auto& list : send_)
    for (std::size_t a : list) scheme.pack_derived(slot_of_own_[a], out), out += W;
  post_records(W);
  stage_two_ran_ = true;
  stats_->exchange_seconds += seconds_since(t0);
  return 0;
}

// Its end: the ghosts' records into the scheme.
int DistributedRhs::finish(SpmRhs& scheme) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t W = scheme.derived_width();
  wait_records();
  for (std::size_t g = 0; g < slot_of_ghost_.size(); ++g) scheme.unpack_derived(slot_of_ghost_[g], record_in_.data() + g * W);
  stats_->bytes_received += double(record_in_.size() * sizeof(double));
  stats_->exchange_seconds += seconds_since(t0);
  return 0;
}

// record_out_ to the peers, record_in_ from them (W doubles a row): MPI_Alltoallv, or (overlap) one
// MPI_Irecv and one MPI_Isend per peer with rows to exchange, completed by wait_records().
void DistributedRhs::post_records(std::size_t W) {
  record_in_.resize(W * slot_of_ghost_.size());
  if (!overlap_) {
    alltoallv(record_out_.data(), record_in_.data(), W);
    return;
  }
  requests_.clear();
  // One request per peer with rows to exchange: post(rows at W * displs[r], counts[r] rows, r, request).
  const auto per_peer = [&](const std::vector<int>& counts, const std::vector<int>& displs, auto post) {
    for (int r = 0; r < size_; ++r) {
      const std::size_t k = static_cast<std::size_t>(r);
      if (counts[k] == 0) continue;
      requests_.emplace_back();
      post(W * static_cast<std::size_t>(displs[k]), counts[k] * static_cast<int>(W), r, &requests_.back());
    }
  };
  per_peer(recv_counts_, recv_displs_, [&](std::size_t at, int count, int r, MPI_Request* q) {
    MPI_Irecv(record_in_.data() + at, count, MPI_DOUBLE, r, kRecordTag, comm_, q);
  });
  per_peer(send_counts_, send_displs_, [&](std::size_t at, int count, int r, MPI_Request* q) {
    MPI_Isend(record_out_.data() + at, count, MPI_DOUBLE, r, kRecordTag, comm_, q);
  });
}

void DistributedRhs::wait_records() {
  if (overlap_) MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
}

// One reduction after the scheme's evaluation: every rank's return code alike (the most
// serious one: any < 0, else the largest), the largest new h of the own particles and the
// Courant limit over them. SPM's own limit covers only its active particles, the own ones,
// with the cleaning wave; GSPM's covers the ghosts too, so its limit is min h / v_sig over
// the own particles (as GSPM's).
DistributedRhs::Outcome DistributedRhs::global_outcome(int rc) {
  const auto t0 = std::chrono::steady_clock::now();
  const ParticleFields& f = inner_->fields();
  double h_max = 0.0, dt = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < layout_.n && !f.h.empty(); ++k) h_max = std::max(h_max, f.h[slot_of_own_[k]]);
  if (setup_.physics.scheme == Scheme::spm) {
    dt = inner_->courant_dt();
  } else {
    for (std::size_t k = 0; k < layout_.n && !f.vsig.empty(); ++k) {
      const std::size_t s = slot_of_own_[k];
      if (f.vsig[s] > 0.0) dt = std::min(dt, f.h[s] / f.vsig[s]);
    }
  }
  double v[4] = {double(-rc), double(rc), h_max, -dt};  // max of -x is -(min x)
  MPI_Allreduce(MPI_IN_PLACE, v, 4, MPI_DOUBLE, MPI_MAX, comm_);
  stats_->sync_seconds += seconds_since(t0);
  const int lowest = static_cast<int>(-v[0]), highest = static_cast<int>(v[1]);
  const int code = lowest < 0 ? lowest : highest;
  if (code != 0 && rc == 0) error_ = "another MPI rank's right-hand side failed (code " + std::to_string(code) + ")";
  return {code, v[2], -v[3]};
}

// The own particles' derivatives, fields and Courant limit (min h / v_sig, as the schemes).
void DistributedRhs::keep_own(const double* ydot_inner, double* ydot) {
  const std::size_t W = row_width(layout_), n = layout_.n;
  std::vector<double> row(W);
  for (std::size_t k = 0; k < n; ++k) {
    copy_row(inner_layout_, ydot_inner, slot_of_own_[k], row.data());
    put_row(layout_, row.data(), k, ydot);
  }
  const ParticleFields& f = inner_->fields();
  auto own = [&](const std::vector<double>& all, std::vector<double>& mine) {
    mine.resize(all.empty() ? 0 : n);
    if (!all.empty())
      for (std::size_t k = 0; k < n; ++k) mine[k] = all[slot_of_own_[k]];
  };
  own(f.rho, fields_.rho);
  own(f.h, fields_.h);
  own(f.omega, fields_.omega);
  own(f.pressure, fields_.pressure);
  own(f.divb, fields_.divb);
  own(f.divb_err, fields_.divb_err);
  own(f.vsig, fields_.vsig);
  if (!fields_.h.empty()) h_ = fields_.h;
}

int DistributedRhs::evaluate(double t, const double* y, double* ydot) {
  error_.clear();
  // At most a few rebuilds: the margin grows with the h of the rebuild.
  for (int attempt = 0; attempt < 4; ++attempt) {
    if (!halo_covers(y)) build_halo(y);
    exchange(y);
    const auto t0 = std::chrono::steady_clock::now();
    stage_two_ran_ = stress_reduced_ = false;
    const double exchanged = stats_->exchange_seconds;  // the second stage's, inside the scheme's evaluation
    const double synced = stats_->sync_seconds;         // max_stress's reduction, likewise
    const int rc = inner_->evaluate(t, inner_y_.data(), inner_ydot_.data());
    // Failed before them: the peers wait in max_stress's reduction, then for the records.
    if (two_stage_ && setup_.physics.stress_fix == StressFix::max_stress && !stress_reduced_) max_stress(0.0);
    if (two_stage_ && !stage_two_ran_) {
      const std::size_t W = static_cast<const SpmRhs&>(*inner_).derived_width();
      record_out_.assign(W * static_cast<std::size_t>(std::accumulate(send_counts_.begin(), send_counts_.end(), 0)), 0.0);
      post_records(W);
      wait_records();
    }
    stats_->scheme_seconds +=
        seconds_since(t0) - (stats_->exchange_seconds - exchanged) - (stats_->sync_seconds - synced);
    if (rc != 0) error_ = inner_->last_error();
    const Outcome o = global_outcome(rc);
    if (o.code != 0) return o.code;
    // Variable h: h may have grown during this evaluation past what the halo covers.
    if (!setup_.physics.fixed_h && !covers(o.h_max)) {
      const ParticleFields& f = inner_->fields();
      for (std::size_t k = 0; k < layout_.n; ++k) h_[k] = f.h[slot_of_own_[k]];
      build_halo(y);
      continue;
    }
    keep_own(inner_ydot_.data(), ydot);
    courant_dt_ = o.courant_dt;
    return 0;
  }
  error_ = "the halo of MPI rank " + std::to_string(rank_) + " did not settle in 4 rebuilds (h keeps growing)";
  return -1;
}

NeighbourWork DistributedRhs::neighbour_work() const {
  NeighbourWork w = inner_ ? inner_->neighbour_work() : NeighbourWork{};
  w.builds += past_work_.builds;
  w.build_seconds += past_work_.build_seconds;
  return w;
}

}  // namespace spmode::parallel
