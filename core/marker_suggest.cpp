#include "core/marker_suggest.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <set>

#include "core/error.hpp"

namespace mimic {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap360(double h) {
  h = std::fmod(h, 360.0);
  return h < 0 ? h + 360 : h;
}

double hue_dist(double a, double b) {
  double d = std::fabs(wrap360(a) - wrap360(b));
  return d > 180 ? 360 - d : d;
}

// Signed hue difference a - b in (-180, 180].
double hue_diff(double a, double b) {
  double d = wrap360(a) - wrap360(b);
  if (d > 180) d -= 360;
  if (d <= -180) d += 360;
  return d;
}

// A compact region of one colour in one frame.
struct Blob {
  double x = 0, y = 0, r = 0;  // centre (continuous coordinates), radius from the area
  double hue = 0, sat = 0, val = 0;
  int area = 0;
  double round = 0;  // 0..1, how disc-like
  std::vector<std::array<float, 3>> px;  // a sample of its pixels' h, s, v
};

// Hue noise grows as the chroma falls: the hue tolerance of a region of chroma c (0..1).
double hue_tolerance(double s, double v) {
  const double c = std::max(0.02, s * v);
  return std::clamp(3.0 * 60.0 * (6.0 / 255.0) / c, 5.0, 20.0);
}

// Finds the disc-like regions of one colour in a frame: regions grown from colourful pixels, each
// pixel compared with the region's reference colour (no chaining through gradients).
std::vector<Blob> frame_blobs(const cv::Mat& bgr, const SuggestOptions& o) {
  cv::Mat f, hsv;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255);
  cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);  // H 0..360, S and V 0..1
  const int W = bgr.cols, H = bgr.rows;
  std::vector<int> label(std::size_t(W) * std::size_t(H), 0);
  std::vector<Blob> out;
  std::vector<int> stack, members;
  const double max_area = kPi * o.max_radius * o.max_radius * 1.6;
  const double min_area = kPi * o.min_radius * o.min_radius * 0.5;
  int next = 0;
  auto at = [&](int x, int y) { return hsv.at<cv::Vec3f>(y, x); };
  for (int y0 = 0; y0 < H; ++y0)
    for (int x0 = 0; x0 < W; ++x0) {
      const cv::Vec3f p0 = at(x0, y0);
      if (label[std::size_t(y0) * std::size_t(W) + std::size_t(x0)] || p0[1] < o.min_saturation ||
          p0[2] < o.min_value)
        continue;
      // The reference: the seed's 3x3 neighbourhood of similar pixels.
      double cs = 0, sn = 0, ss = 0, sv = 0, nref = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = x0 + dx, y = y0 + dy;
          if (x < 0 || y < 0 || x >= W || y >= H) continue;
          const cv::Vec3f q = at(x, y);
          if (q[1] < o.min_saturation || hue_dist(q[0], p0[0]) > 15) continue;
          cs += std::cos(q[0] * kPi / 180), sn += std::sin(q[0] * kPi / 180);
          ss += q[1], sv += q[2], nref += 1;
        }
      double rh = wrap360(std::atan2(sn, cs) * 180 / kPi), rs = ss / nref, rv = sv / nref;
      const int id = ++next;
      members.clear();
      stack.clear();
      stack.push_back(y0 * W + x0);
      label[std::size_t(y0) * std::size_t(W) + std::size_t(x0)] = id;
      double th = hue_tolerance(rs, rv), ts = std::max(0.1, 0.3 * rs);
      double as = 0, av = 0;  // running sums for a re-centred reference
      double ac = 0, asn = 0;
      bool recentred = false;
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        members.push_back(i);
        const int x = i % W, y = i / W;
        const cv::Vec3f q = at(x, y);
        ac += std::cos(q[0] * kPi / 180), asn += std::sin(q[0] * kPi / 180);
        as += q[1], av += q[2];
        if (!recentred && members.size() == 24) {
          rh = wrap360(std::atan2(asn, ac) * 180 / kPi);
          rs = as / 24, rv = av / 24;
          th = hue_tolerance(rs, rv), ts = std::max(0.1, 0.3 * rs);
          recentred = true;
        }
        const int nb[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
        for (const auto& n : nb) {
          if (n[0] < 0 || n[1] < 0 || n[0] >= W || n[1] >= H) continue;
          const std::size_t j = std::size_t(n[1]) * std::size_t(W) + std::size_t(n[0]);
          if (label[j]) continue;
          const cv::Vec3f c = at(n[0], n[1]);
          if (c[1] < o.min_saturation * 0.7 || c[2] < o.min_value * 0.7) continue;
          if (hue_dist(c[0], rh) > th || std::fabs(c[1] - rs) > ts || c[2] < 0.4 * rv ||
              c[2] > std::min(1.0, 1.7 * rv + 0.05))
            continue;
          label[j] = id;
          stack.push_back(int(j));
        }
      }
      const double n = double(members.size());
      if (n < min_area || n > max_area) continue;
      Blob b;
      double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
      int bx0 = W, by0 = H, bx1 = 0, by1 = 0;
      for (int i : members) {
        const int x = i % W, y = i / W;
        sx += x, sy += y, sxx += double(x) * x, syy += double(y) * y, sxy += double(x) * y;
        bx0 = std::min(bx0, x), bx1 = std::max(bx1, x), by0 = std::min(by0, y),
        by1 = std::max(by1, y);
      }
      const double mx = sx / n, my = sy / n;
      const double vxx = sxx / n - mx * mx + 1.0 / 12, vyy = syy / n - my * my + 1.0 / 12,
                   vxy = sxy / n - mx * my;
      const double tr = vxx + vyy, det = std::max(1e-9, vxx * vyy - vxy * vxy);
      const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
      const double l1 = tr / 2 + disc, l2 = std::max(1e-9, tr / 2 - disc);
      const double elong = std::sqrt(l2 / l1);
      const double fill = n / (4 * kPi * std::sqrt(det));
      const double extent = n / double((bx1 - bx0 + 1) * (by1 - by0 + 1));
      b.x = mx + 0.5, b.y = my + 0.5;
      b.area = int(n);
      // The radius of the disc the region fills (holes such as a highlight do not shrink it).
      b.r = std::sqrt(std::max(n, 4 * std::sqrt(det) * kPi) / kPi);
      if (b.r < o.min_radius || b.r > o.max_radius) continue;
      // Disc-like: round, filled, about pi/4 of its box.
      const double ext_s = std::exp(-std::pow((extent - 0.785) / 0.1, 2));
      b.round = std::clamp(std::min(fill, 1.0 / fill), 0.0, 1.0) * elong * ext_s;
      if (b.round < 0.35) continue;
      double hc = 0, hs = 0, s = 0, v = 0;
      const std::size_t stride = std::max<std::size_t>(1, members.size() / 200);
      for (std::size_t k = 0; k < members.size(); ++k) {
        const int i = members[k];
        const cv::Vec3f q = at(i % W, i / W);
        hc += std::cos(q[0] * kPi / 180), hs += std::sin(q[0] * kPi / 180);
        s += q[1], v += q[2];
        if (k % stride == 0) b.px.push_back({q[0], q[1], q[2]});
      }
      b.hue = wrap360(std::atan2(hs, hc) * 180 / kPi);
      b.sat = s / n;
      b.val = v / n;
      out.push_back(std::move(b));
    }
  return out;
}

// A candidate followed over the clip.
struct Track {
  std::vector<int> frame;  // frames it was found in
  std::vector<Blob> blobs;
  std::vector<cv::Point2d> world;  // position with the camera's motion taken out
  double hue = 0, sat = 0, val = 0, r = 0;
  double presence = 0, motion = 0;
  int last = -1;
  cv::Point2d vel{0, 0};
  std::string why;  // why it was rejected, empty when kept
};

double colour_dist(const Blob& a, double hue, double sat) {
  // Hue counts for less when the colour is pale.
  const double w = std::min(1.0, std::min(a.sat, sat) / 0.3);
  return w * hue_dist(a.hue, hue) / 10.0 + std::fabs(a.sat - sat) / 0.12;
}

// Splits a sided name into (side, base): "l_elbow" -> ('l', "elbow"), "RightKnee" -> ('r',
// "knee"), "ankle.L" -> ('l', "ankle"); side 0 when the name has none.
std::pair<char, std::string> side_of(const std::string& name) {
  std::string low = name;
  for (char& c : low) c = char(std::tolower(static_cast<unsigned char>(c)));
  auto strip = [](std::string s) {
    while (!s.empty() && (s.front() == '_' || s.front() == '.' || s.front() == '-'))
      s.erase(s.begin());
    while (!s.empty() && (s.back() == '_' || s.back() == '.' || s.back() == '-')) s.pop_back();
    return s;
  };
  for (auto [pre, side] : {std::pair{"left", 'l'}, {"right", 'r'}}) {
    const std::size_t n = std::strlen(pre);
    if (low.rfind(pre, 0) == 0 && low.size() > n) return {side, strip(low.substr(n))};
    if (low.size() > n && low.compare(low.size() - n, n, pre) == 0)
      return {side, strip(low.substr(0, low.size() - n))};
  }
  if (low.size() > 2 && (low[0] == 'l' || low[0] == 'r') &&
      (low[1] == '_' || low[1] == '.' || low[1] == '-'))
    return {low[0], strip(low.substr(2))};
  if (low.size() > 2 && (low.back() == 'l' || low.back() == 'r') &&
      (low[low.size() - 2] == '_' || low[low.size() - 2] == '.' || low[low.size() - 2] == '-'))
    return {low.back(), strip(low.substr(0, low.size() - 2))};
  return {0, low};
}

struct Pair {
  double mean = 0, sd = 0;
  int n = 0;
};

}  // namespace

Suggestion suggest_profile(const cv::Mat& bgr, const SuggestOptions& o) {
  return suggest_profile(std::vector<cv::Mat>{bgr}, o);
}

Suggestion suggest_profile(const std::vector<cv::Mat>& clip, const SuggestOptions& o) {
  if (clip.empty()) throw Error("suggest: no frames");
  for (const cv::Mat& m : clip)
    if (m.empty() || m.type() != CV_8UC3 || m.size() != clip[0].size())
      throw Error("suggest: expected 8-bit colour frames of one size");
  const int W = clip[0].cols, H = clip[0].rows;
  const std::size_t nf = clip.size();
  if (o.layout && o.layout->size() > 250) throw Error("suggest: a layout of at most 250 markers");

  // 1. Blobs per frame, the camera's motion (phase correlation of the grey frames).
  std::vector<std::vector<Blob>> blobs(nf);
  std::vector<cv::Point2d> cam(nf, {0, 0});
  cv::Mat prev, grey, window;
  for (std::size_t f = 0; f < nf; ++f) {
    blobs[f] = frame_blobs(clip[f], o);
    cv::Mat g;
    cv::cvtColor(clip[f], g, cv::COLOR_BGR2GRAY);
    g.convertTo(grey, CV_64F);
    if (f == 0) {
      cv::createHanningWindow(window, grey.size(), CV_64F);
    } else {
      const cv::Point2d d = cv::phaseCorrelate(prev, grey, window);
      cam[f] = cam[f - 1] + d;
    }
    prev = grey.clone();
  }
  std::size_t nblobs = 0;
  for (const auto& b : blobs) nblobs += b.size();
  if (nblobs == 0)
    throw Error("suggest: no round colour blobs of radius " + std::to_string(o.min_radius) + ".." +
                std::to_string(o.max_radius) + " px (saturation >= " +
                std::to_string(o.min_saturation) + ", value >= " + std::to_string(o.min_value) +
                ")");

  // 2. Follow the blobs: each frame's blobs continue the tracks of similar colour and size
  //    nearest to where they were (in the scene's coordinates, the camera's motion taken out).
  std::vector<Track> tracks;
  for (std::size_t f = 0; f < nf; ++f) {
    std::vector<std::array<double, 3>> cands;  // cost, track, blob
    for (std::size_t b = 0; b < blobs[f].size(); ++b) {
      const Blob& bl = blobs[f][b];
      const cv::Point2d w(bl.x - cam[f].x, bl.y - cam[f].y);
      for (std::size_t t = 0; t < tracks.size(); ++t) {
        Track& tr = tracks[t];
        const int gap = int(f) - tr.last;
        if (gap <= 0 || gap > 12) continue;
        const cv::Point2d pred = tr.world.back() + tr.vel * double(gap);
        const double d = cv::norm(w - pred);
        const double gate = std::max(25.0, 4.0 * tr.r) + 8.0 * gap;
        if (d > gate) continue;
        const double cd = colour_dist(bl, tr.hue, tr.sat);
        if (cd > 2.5) continue;
        const double rr = bl.r / std::max(0.5, tr.r);
        if (rr < 0.6 || rr > 1.6) continue;
        cands.push_back({d / gate + 0.5 * cd + std::fabs(std::log(rr)), double(t), double(b)});
      }
    }
    std::sort(cands.begin(), cands.end());
    std::vector<char> bused(blobs[f].size(), 0), tused(tracks.size(), 0);
    for (const auto& c : cands) {
      const std::size_t t = std::size_t(c[1]), b = std::size_t(c[2]);
      if (bused[b] || tused[t]) continue;
      bused[b] = tused[t] = 1;
      Track& tr = tracks[t];
      const Blob& bl = blobs[f][b];
      const cv::Point2d w(bl.x - cam[f].x, bl.y - cam[f].y);
      const int gap = int(f) - tr.last;
      tr.vel = 0.5 * tr.vel + 0.5 * (w - tr.world.back()) / double(gap);
      tr.frame.push_back(int(f));
      tr.blobs.push_back(bl);
      tr.world.push_back(w);
      tr.last = int(f);
      const double k = 1.0 / double(tr.frame.size());
      tr.hue = wrap360(tr.hue + k * hue_diff(bl.hue, tr.hue));
      tr.sat += k * (bl.sat - tr.sat);
      tr.val += k * (bl.val - tr.val);
      tr.r += k * (bl.r - tr.r);
    }
    for (std::size_t b = 0; b < blobs[f].size(); ++b) {
      if (bused[b]) continue;
      Track tr;
      const Blob& bl = blobs[f][b];
      tr.frame.push_back(int(f));
      tr.blobs.push_back(bl);
      tr.world.push_back({bl.x - cam[f].x, bl.y - cam[f].y});
      tr.hue = bl.hue, tr.sat = bl.sat, tr.val = bl.val, tr.r = bl.r;
      tr.last = int(f);
      tracks.push_back(std::move(tr));
    }
  }

  // 3. What is a marker: there most of the time, moving with the figure (clips), round.
  const bool moving = nf >= 8;
  Suggestion out;
  out.frames = nf;
  std::vector<std::size_t> keep;
  for (std::size_t t = 0; t < tracks.size(); ++t) {
    Track& tr = tracks[t];
    tr.presence = double(tr.frame.size()) / double(nf);
    double mx = 0, my = 0;
    for (const auto& p : tr.world) mx += p.x, my += p.y;
    mx /= double(tr.world.size()), my /= double(tr.world.size());
    double spread = 0;
    for (const auto& p : tr.world) spread = std::max(spread, std::hypot(p.x - mx, p.y - my));
    tr.motion = spread;
    double round = 0;
    for (const auto& b : tr.blobs) round += b.round;
    round /= double(tr.blobs.size());
    if (moving && tr.presence < 0.5)
      tr.why = "comes and goes";
    else if (moving && tr.motion < std::max(1.2, 0.15 * tr.r))
      tr.why = "still (clutter)";
    else if (round < 0.5)
      tr.why = "not round";
    if (tr.why.empty()) keep.push_back(t);
  }
  auto reject = [&](std::size_t t, const std::string& why) {
    const Track& tr = tracks[t];
    if (tr.presence < 0.1 && nf > 1) return;  // a speck of one frame is not worth a line
    SuggestRejected r;
    r.x = tr.blobs.front().x, r.y = tr.blobs.front().y, r.radius = tr.r, r.hue = tr.hue;
    r.sat = tr.sat;
    r.why = why;
    out.rejected.push_back(r);
  };
  for (std::size_t t = 0; t < tracks.size(); ++t)
    if (!tracks[t].why.empty()) reject(t, tracks[t].why);

  // Pair statistics of the kept tracks over the frames both were seen in.
  const std::size_t nk = keep.size();
  std::vector<Pair> pairs(nk * nk);
  double fig_x0 = 1e18, fig_x1 = -1e18, fig_y0 = 1e18, fig_y1 = -1e18;
  for (std::size_t a = 0; a < nk; ++a) {
    const Track& ta = tracks[keep[a]];
    for (const auto& p : ta.world)
      fig_x0 = std::min(fig_x0, p.x), fig_x1 = std::max(fig_x1, p.x),
      fig_y0 = std::min(fig_y0, p.y), fig_y1 = std::max(fig_y1, p.y);
    for (std::size_t b = a + 1; b < nk; ++b) {
      const Track& tb = tracks[keep[b]];
      std::vector<double> d;
      std::size_t i = 0, j = 0;
      while (i < ta.frame.size() && j < tb.frame.size()) {
        if (ta.frame[i] < tb.frame[j])
          ++i;
        else if (ta.frame[i] > tb.frame[j])
          ++j;
        else
          d.push_back(cv::norm(ta.world[i++] - tb.world[j++]));
      }
      Pair p;
      p.n = int(d.size());
      if (!d.empty()) {
        for (double x : d) p.mean += x;
        p.mean /= double(d.size());
        for (double x : d) p.sd += (x - p.mean) * (x - p.mean);
        p.sd = std::sqrt(p.sd / double(d.size()));
      }
      pairs[a * nk + b] = pairs[b * nk + a] = p;
    }
  }
  const double fig = std::max(20.0, std::hypot(fig_x1 - fig_x0, fig_y1 - fig_y0));
  // Cost of a bone between kept tracks a and b: bones keep their length and are short.
  auto bone_cost = [&](std::size_t a, std::size_t b) {
    const Pair& p = pairs[a * nk + b];
    const double ra = tracks[keep[a]].r, rb = tracks[keep[b]].r;
    if (p.n < 2) return 1e3;
    return p.sd / std::max(p.mean, ra + rb) + 1.0 * p.mean / fig;
  };

  std::vector<std::size_t> chosen;      // kept-track index per output marker
  std::vector<std::string> names;
  std::vector<Bone> bones;
  if (o.layout) {
    const Layout& L = *o.layout;
    const std::size_t n = L.size();
    if (nk < n) {
      throw Error("suggest: the layout has " + std::to_string(n) + " markers, but only " +
                  std::to_string(nk) + " marker-like blobs were found" +
                  (tracks.size() > nk ? " (" + std::to_string(tracks.size() - nk) +
                                            " more were left out as clutter, distractors or "
                                            "not round)"
                                      : ""));
    }
    // Adjacency of the layout; an order in which every marker after the first is joined to an
    // earlier one when the layout's bones allow (breadth first from the best-connected marker).
    std::vector<std::vector<std::size_t>> adj(n);
    for (const Bone& b : L.bones()) adj[b.a].push_back(b.b), adj[b.b].push_back(b.a);
    std::vector<std::size_t> order;
    std::vector<char> seen(n, 0);
    while (order.size() < n) {
      std::size_t root = n;
      for (std::size_t i = 0; i < n; ++i)
        if (!seen[i] && (root == n || adj[i].size() > adj[root].size())) root = i;
      seen[root] = 1;
      order.push_back(root);
      for (std::size_t q = order.size() - 1; q < order.size(); ++q)
        for (std::size_t nb : adj[order[q]])
          if (!seen[nb]) seen[nb] = 1, order.push_back(nb);
    }
    // Beam search over assignments in that order.
    struct State {
      std::vector<int> of;  // layout marker -> kept track (-1 unassigned)
      double cost = 0;
    };
    std::vector<State> beam{State{std::vector<int>(n, -1), 0}};
    const std::size_t width = 3000;
    // Unary: a marker-like track seen rarely is a worse choice.
    auto unary = [&](std::size_t a) { return 0.3 * (1 - tracks[keep[a]].presence); };
    for (std::size_t step = 0; step < n; ++step) {
      const std::size_t m = order[step];
      std::vector<State> next;
      for (const State& s : beam) {
        std::vector<char> used(nk, 0);
        for (int v : s.of)
          if (v >= 0) used[std::size_t(v)] = 1;
        for (std::size_t a = 0; a < nk; ++a) {
          if (used[a]) continue;
          double c = s.cost + unary(a);
          for (std::size_t nb : adj[m])
            if (s.of[nb] >= 0) c += bone_cost(a, std::size_t(s.of[nb]));
          State t = s;
          t.of[m] = int(a);
          t.cost = c;
          next.push_back(std::move(t));
        }
      }
      std::sort(next.begin(), next.end(),
                [](const State& x, const State& y) { return x.cost < y.cost; });
      if (next.size() > width) next.resize(width);
      beam = std::move(next);
    }
    State best = beam.front();
    // Left and right: the figure's right side is at smaller x when it faces the camera. Swap
    // mirrored pairs that came out the other way round.
    std::map<std::string, std::array<int, 2>> sided;  // base name -> layout index of l, r
    for (std::size_t i = 0; i < n; ++i) {
      auto [side, base] = side_of(L.names()[i]);
      if (!side) continue;
      auto& e = sided.try_emplace(base, std::array<int, 2>{-1, -1}).first->second;
      e[side == 'l' ? 0 : 1] = int(i);
    }
    std::vector<std::array<int, 2>> mirrored;
    for (const auto& [base, e] : sided)
      if (e[0] >= 0 && e[1] >= 0) mirrored.push_back(e);
    const std::size_t nl = mirrored.size();
    // Limbs are decided one connected group of sided markers at a time (an arm, a leg).
    if (nl > 0) {
      std::vector<int> group(n, -1);
      int ng = 0;
      for (const auto& e : mirrored) {
        if (group[std::size_t(e[0])] >= 0) continue;
        // Flood over bones through left-sided markers.
        std::vector<std::size_t> st{std::size_t(e[0])};
        group[std::size_t(e[0])] = ng;
        while (!st.empty()) {
          const std::size_t i = st.back();
          st.pop_back();
          for (std::size_t nb : adj[i])
            if (group[nb] < 0 && side_of(L.names()[nb]).first == 'l')
              group[nb] = ng, st.push_back(nb);
        }
        ++ng;
      }
      for (int g = 0; g < ng; ++g) {
        double sl = 0, sr = 0;
        std::vector<std::array<int, 2>> members;
        for (const auto& e : mirrored)
          if (group[std::size_t(e[0])] == g) {
            members.push_back(e);
            const Track& tl = tracks[keep[std::size_t(best.of[std::size_t(e[0])])]];
            const Track& tr = tracks[keep[std::size_t(best.of[std::size_t(e[1])])]];
            for (const auto& p : tl.world) sl += p.x / double(tl.world.size());
            for (const auto& p : tr.world) sr += p.x / double(tr.world.size());
          }
        const bool right_is_left_in_image = sr < sl;
        if (right_is_left_in_image != o.facing_camera)
          for (const auto& e : members)
            std::swap(best.of[std::size_t(e[0])], best.of[std::size_t(e[1])]);
      }
    }
    for (std::size_t i = 0; i < n; ++i) chosen.push_back(std::size_t(best.of[i]));
    names = L.names();
    bones = L.bones();
    std::set<std::size_t> in(chosen.begin(), chosen.end());
    for (std::size_t a = 0; a < nk; ++a)
      if (!in.count(a)) reject(keep[a], "not part of the figure (does not fit the layout)");
    char buf[128];
    std::snprintf(buf, sizeof buf, "layout matched with a bone cost of %.3f", best.cost);
    out.notes.push_back(buf);
  } else {
    // Without a layout: each candidate's best bone to another candidate tells whether it is part
    // of the figure; the best `markers` (or all that are) are kept.
    std::vector<std::pair<double, std::size_t>> score;
    for (std::size_t a = 0; a < nk; ++a) {
      double best = 1e3;
      for (std::size_t b = 0; b < nk; ++b)
        if (b != a) best = std::min(best, bone_cost(a, b));
      score.push_back({best + 0.3 * (1 - tracks[keep[a]].presence), a});
    }
    std::sort(score.begin(), score.end());
    const std::size_t want = o.markers ? o.markers : nk;
    if (o.markers && nk < o.markers)
      throw Error("suggest: " + std::to_string(o.markers) + " markers asked for, only " +
                  std::to_string(nk) + " marker-like blobs were found");
    for (std::size_t i = 0; i < nk; ++i) {
      const std::size_t a = score[i].second;
      if (i < want && (o.markers || nf < 8 || score[i].first < 0.6))
        chosen.push_back(a);
      else
        reject(keep[a], "not part of the figure");
    }
    // Top to bottom in the first frame each was seen.
    std::sort(chosen.begin(), chosen.end(), [&](std::size_t a, std::size_t b) {
      const Blob& x = tracks[keep[a]].blobs.front();
      const Blob& y = tracks[keep[b]].blobs.front();
      return x.y != y.y ? x.y < y.y : x.x < y.x;
    });
    for (std::size_t i = 0; i < chosen.size(); ++i) names.push_back("marker" + std::to_string(i + 1));
  }
  if (chosen.empty()) throw Error("suggest: no marker of a moving figure was found");

  // 4. Colour windows from the markers' own pixels.
  struct Colour {
    double h, s, v, hsd;  // centre, hue spread
    double s_lo, s_hi, v_lo;
    int group = -1;
  };
  std::vector<Colour> col(chosen.size());
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    const Track& tr = tracks[keep[chosen[i]]];
    std::vector<double> dh, ss, vv;
    for (const Blob& b : tr.blobs)
      for (const auto& p : b.px) {
        dh.push_back(hue_diff(p[0], tr.hue));
        ss.push_back(p[1]);
        vv.push_back(p[2]);
      }
    auto pct = [](std::vector<double> v, double q) {
      std::sort(v.begin(), v.end());
      return v[std::size_t(std::clamp(q * double(v.size() - 1), 0.0, double(v.size() - 1)))];
    };
    Colour c;
    const double med = pct(dh, 0.5);
    c.h = wrap360(tr.hue + med);
    std::vector<double> ad;
    for (double d : dh) ad.push_back(std::fabs(d - med));
    c.hsd = 1.4826 * pct(ad, 0.5);
    c.s = pct(ss, 0.5);
    c.v = pct(vv, 0.5);
    c.s_lo = pct(ss, 0.03), c.s_hi = pct(ss, 0.97);
    c.v_lo = pct(vv, 0.05);
    col[i] = c;
  }
  // Markers of one colour (hue and saturation within their noise) share a window.
  int groups = 0;
  for (std::size_t i = 0; i < col.size(); ++i) {
    if (col[i].group >= 0) continue;
    col[i].group = groups;
    for (std::size_t j = i + 1; j < col.size(); ++j) {
      if (col[j].group >= 0) continue;
      const double tol_h = std::max(3.0, 1.5 * (col[i].hsd + col[j].hsd));
      if (hue_dist(col[i].h, col[j].h) <= tol_h && std::fabs(col[i].s - col[j].s) < 0.08 &&
          std::fabs(col[i].v - col[j].v) < 0.15)
        col[j].group = groups;
    }
    ++groups;
  }
  struct Window {
    double h, hw, s_lo, s_hi, v_lo;
  };
  std::vector<Window> win(static_cast<std::size_t>(groups));
  for (int g = 0; g < groups; ++g) {
    double cs = 0, sn = 0, hs = 0, slo = 1, shi = 0, vlo = 1, smed = 0;
    int k = 0;
    for (const Colour& c : col)
      if (c.group == g) {
        cs += std::cos(c.h * kPi / 180), sn += std::sin(c.h * kPi / 180);
        hs = std::max(hs, c.hsd);
        slo = std::min(slo, c.s_lo), shi = std::max(shi, c.s_hi), vlo = std::min(vlo, c.v_lo);
        smed += c.s;
        ++k;
      }
    smed /= k;
    Window w;
    w.h = wrap360(std::atan2(sn, cs) * 180 / kPi);
    w.hw = std::clamp(3.0 * hs + 2.0, 4.0, 20.0);
    if (smed >= 0.5) {
      w.s_lo = std::max(0.1, slo - 0.15), w.s_hi = 1;
    } else {
      w.s_lo = std::max(0.05, slo - 0.08), w.s_hi = std::min(1.0, shi + 0.15);
    }
    w.v_lo = std::clamp(vlo * 0.6, 0.12, 0.9);
    win[std::size_t(g)] = w;
  }
  // Windows of different colours whose saturation and value ranges meet are kept apart in hue:
  // each reaches at most to just short of the middle between the two.
  for (int a = 0; a < groups; ++a)
    for (int b = a + 1; b < groups; ++b) {
      Window& x = win[std::size_t(a)];
      Window& y = win[std::size_t(b)];
      const bool sv = std::max(x.s_lo, y.s_lo) < std::min(x.s_hi, y.s_hi);
      if (!sv) continue;
      const double d = hue_dist(x.h, y.h);
      if (x.hw + y.hw < d - 0.5) continue;
      // Split the gap in proportion to the spreads.
      const double share = x.hw / (x.hw + y.hw);
      x.hw = std::max(0.5, std::min(x.hw, d * share - 0.5));
      y.hw = std::max(0.5, std::min(y.hw, d * (1 - share) - 0.5));
    }
  out.hue_clusters = groups;

  // 5. The profile.
  out.profile.frame_height = H;
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    const Track& tr = tracks[keep[chosen[i]]];
    const Window& w = win[std::size_t(col[i].group)];
    MarkerSpec s;
    s.name = names[i];
    auto r1 = [](double v) { return std::round(v * 10) / 10; };
    auto r2 = [](double v) { return std::round(v * 100) / 100; };
    s.hsv.h_lo = wrap360(r1(w.h - w.hw));
    s.hsv.h_hi = wrap360(r1(w.h + w.hw));
    if (s.hsv.h_hi == 0) s.hsv.h_hi = 360;
    if (w.hw >= 179.5) s.hsv.h_lo = 0, s.hsv.h_hi = 360;
    s.hsv.s_lo = r2(w.s_lo), s.hsv.s_hi = r2(w.s_hi);
    s.hsv.v_lo = r2(w.v_lo), s.hsv.v_hi = 1;
    std::vector<double> radii;
    for (const Blob& b : tr.blobs) radii.push_back(b.r);
    std::nth_element(radii.begin(), radii.begin() + long(radii.size() / 2), radii.end());
    s.size = std::clamp(r1(radii[radii.size() / 2]), 1.0, 200.0);
    const cv::Point2d p0 = tr.world.front() + cam[0];
    s.position = std::array<double, 2>{std::clamp(std::round(p0.x / W * 1000) / 1000, 0.0, 1.0),
                                       std::clamp(std::round(p0.y / H * 1000) / 1000, 0.0, 1.0)};
    out.profile.markers.push_back(s);
    SuggestedMarker m;
    m.name = names[i];
    m.x = p0.x, m.y = p0.y;
    m.radius = s.size;
    m.hue = col[i].h, m.sat = col[i].s, m.val = col[i].v;
    m.presence = tr.presence;
    m.motion = tr.motion;
    out.markers.push_back(m);
  }
  out.profile.bones = bones;
  if (out.profile.markers.size() > 250)
    throw Error("suggest: " + std::to_string(out.profile.markers.size()) +
                " markers found, more than a profile holds (250)");
  return out;
}

}  // namespace mimic
