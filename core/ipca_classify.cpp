// IncrementalPca's time-warped nearest-neighbour classification (ClassifyBy::warped_neighbour):
// the stored coefficients of every class, and the sequence, as trajectories through the
// eigenspace, compared by core/classifier.hpp. Kept apart from core/ipca.cpp (the learning).
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/classifier.hpp"
#include "core/ipca.hpp"
#include "core/warp_search.hpp"

namespace mimic {

using Eigen::Index;
using Eigen::MatrixXd;

namespace {
// Mirror images of each other: on MSR Action3D's classes (none are) the nearest other class's
// mean is at least 0.42 times as far as the own mean (docs/evaluation.md); true mirror pairs
// (the humanoid's M1 and M2) are two orders of magnitude nearer.
constexpr double kMirrorPartner = 0.25;
}  // namespace

std::vector<std::pair<double, std::size_t>> IncrementalPca::warped_distances(const Sequence& seq,
                                                                             bool* mirrored) {
  // Everything here is in "E^T X" form: a stored coefficient a = E^T (X - mu) becomes a + E^T mu,
  // so that a frame's coordinates do not depend on where in the sequence it lies (mu is a
  // sequence of mean frames, and warping moves frames along the sequence).
  if (!offline()) flush_store();
  const Index q = cols_;
  const double v = cfg_.warp.velocity, dsp = cfg_.warp.displacement;
  const int radius = warp_radius(std::size_t(q), cfg_.warp.window);
  WarpCache& cache = warp_cache_;
  if (cache.updates != updates_ || cache.classes != classes_.size() || cache.E != E_ ||
      cache.mu != mu_) {
    const MatrixXd offset = E_.transpose() * mu_;  // k x q
    std::vector<int> cls;
    std::vector<const MatrixXd*> stored;
    std::vector<MatrixXd> means;  // classes with no stored sample: their mean trajectory
    means.reserve(classes_.size());
    std::vector<MatrixXd> raw_coeffs;
    if (offline()) {
      raw_coeffs.reserve(raw_.size());
      for (const auto& r : raw_)
        if (r.cls >= 0) {
          raw_coeffs.push_back(E_.transpose() * (r.X - mu_));
          stored.push_back(&raw_coeffs.back());
          cls.push_back(r.cls);
        }
    }
    for (std::size_t i = 0; i < classes_.size(); ++i) {
      const auto& c = classes_[i];
      if (c.n <= 0) continue;
      bool any = std::find(cls.begin(), cls.end(), int(i)) != cls.end();
      if (!offline())
        for (const auto& s : c.store)
          if (s.rows() == E_.cols() && s.cols() == q) {
            stored.push_back(&s);
            cls.push_back(int(i));
            any = true;
          }
      if (!any) {
        means.push_back(E_.transpose() * (c.mean - mu_));
        stored.push_back(&means.back());
        cls.push_back(int(i));
      }
    }
    // frame_features adds rows only for trajectories of 2+ frames: in the spatio-temporal space a
    // sequence is one column and has no velocity or displacement.
    const Index dim = frame_feature_rows(E_.cols(), q, v, dsp);
    MatrixXd features(dim, q * Index(stored.size()));
    for (std::size_t e = 0; e < stored.size(); ++e)
      features.middleCols(Index(e) * q, q) = frame_features(*stored[e] + offset, v, dsp);
    // Packed with their envelopes for the pruned search (core/warp_search.hpp): 3 * dim rows.
    pack_exemplars(features, int(q), radius, cache.exemplars);
    // The shortlist's first stage reads the leading rows only: a store of its own (a copy of
    // them, so that its search streams through memory as the full one does).
    const int rows = cfg_.warp.shortlist_rows;
    if (rows > 0 && rows < dim) {
      pack_exemplars(features.topRows(rows), int(q), radius, cache.lead);
      cache.lead_rows = rows;
    } else {
      cache.lead.resize(0, 0);
      cache.lead_rows = 0;
    }
    cache.cls = std::move(cls);
    cache.updates = updates_;
    cache.classes = classes_.size();
    cache.E = E_;
    cache.mu = mu_;
  }
  std::vector<std::pair<double, std::size_t>> out;
  if (cache.cls.empty()) return out;
  const MatrixXd& exemplars = cache.exemplars;
  const std::vector<int>& cls = cache.cls;
  // The exact search, or with WarpConfig::shortlist_rows the shortlist's two stages: the same
  // for the direct and the mirrored sequence, so a decision, its runner-up and margin, the unknown
  // threshold and the self-training gate all read the same kind of distances.
  auto search = [&](const MatrixXd& X, double ceiling) {
    const MatrixXd f = frame_features(E_.transpose() * X, v, dsp);
    if (cache.lead_rows > 0)
      return nearest_classes_shortlist(f, exemplars, cache.lead, cls, int(classes_.size()), radius,
                                       cache.lead_rows, cfg_.warp.shortlist_classes, ceiling);
    return nearest_classes_packed(f, exemplars, cls, int(classes_.size()), radius, ceiling);
  };
  NearestClasses direct = search(work(seq), std::numeric_limits<double>::infinity());
  const std::vector<std::size_t> map =
      cfg_.warp.mirror > 0 && cfg_.space == SampleSpace::kSpatial && !layout_.empty() &&
              Index(layout_.rows()) == seq.X.rows()
          ? mirror_map(layout_)
          : std::vector<std::size_t>{};
  if (!map.empty() && direct.best >= 0) {
    int root = -1;
    if (preparation_ && (preparation_->normalise.mode == Normalisation::root ||
                         preparation_->normalise.mode == Normalisation::root_scale))
      if (auto r = layout_.index_of(preparation_->normalise.root)) root = int(*r);
    auto mirrored_of = [&](const MatrixXd& X) {
      return mirror_sequence(X, layout_.dims(), std::span(map), root);
    };
    // Only a mirrored match below `mirror` times the direct one matters: search below that first
    // (almost every exemplar is skipped by its bound when the direct match is good), and in full
    // only when there is one.
    const MatrixXd flipped = mirrored_of(work(seq));
    const double ceiling = cfg_.warp.mirror * direct.distance[std::size_t(direct.best)];
    NearestClasses mirror = search(flipped, ceiling);
    // Below the ceiling the search is exact: when it found two classes there, they are the full
    // search's nearest two (every other class is farther); only one needs the full search for
    // the runner-up. (With the shortlist: its first stage keeps the nearest classes below the
    // ceiling, the uncapped shortlist less the classes that cannot come below it, so the same
    // holds of the shortlist's result.)
    if (mirror.best >= 0 && mirror.second < 0)
      mirror = search(flipped, std::numeric_limits<double>::infinity());
    if (mirror.best >= 0 && mirror.distance[std::size_t(mirror.best)] < ceiling) {
      // Classes that are each other's mirror image (raise the right hand / the left hand) must be
      // told apart, not merged: a class whose mean, mirrored, lies within the classes' spread of
      // another class's mean and at least 1 / kMirrorPartner times nearer to it than to its own
      // mean has a mirror partner; a mirrored decision is taken only when neither it nor the
      // direct one has.
      double trace = 0, n = 0;
      for (const auto& c : classes_) {
        trace += c.trace;
        n += c.n;
      }
      const double spread = n > 0 ? std::sqrt(2.0 * trace / n) : 0.0;
      std::vector<MatrixXd> class_means;
      std::vector<std::size_t> which;
      for (std::size_t i = 0; i < classes_.size(); ++i)
        if (classes_[i].n > 0) {
          class_means.push_back(frame_features(E_.transpose() * classes_[i].mean, v, dsp));
          which.push_back(i);
        }
      auto partnered = [&](std::size_t cls_index) {
        const auto it = std::find(which.begin(), which.end(), cls_index);
        if (it == which.end()) return false;
        const MatrixXd mm =
            frame_features(E_.transpose() * mirrored_of(classes_[cls_index].mean), v, dsp);
        const int d = int(mm.rows()), qq = int(mm.cols());
        const double own = warped_distance(
            mm.data(), class_means[std::size_t(it - which.begin())].data(), d, qq, radius);
        for (std::size_t o = 0; o < which.size(); ++o) {
          if (which[o] == cls_index) continue;
          const double other = warped_distance(mm.data(), class_means[o].data(), d, qq, radius);
          if (other < kMirrorPartner * own && other < spread) return true;
        }
        return false;
      };
      if (!partnered(std::size_t(mirror.best)) && !partnered(std::size_t(direct.best))) {
        direct = mirror;
        if (mirrored) *mirrored = true;
      }
    }
  }
  for (std::size_t i = 0; i < direct.distance.size(); ++i)
    if (std::isfinite(direct.distance[i])) out.emplace_back(direct.distance[i], i);
  return out;
}

}  // namespace mimic
