#include "mend/holes/hole_loops.h"

#include "candidate_graph.h"

#include "mend/geometry/principal_axes.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <numeric>
#include <optional>
#include <queue>
#include <string>
#include <tuple>

namespace mend {
namespace {

using namespace loops;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Loops up to this size get the exact O(m^2) diameter; larger ones a farthest-point sweep.
constexpr std::size_t kExactDiameterPoints = 3000;
// keepToTheRim: passes over a loop, and how much farther out (in spacings) a point must lie to
// replace a loop point (less would trade one rim point for its neighbour along the rim).
constexpr int kRimPasses = 3;
// Geodesic radius (along the band, in spacings) of the gate that cuts the band at the seed so
// that the shortest path has to go around the loop: more than the band's width plus one link.
constexpr double kGateRadius = 6.0;
// A seed at least this probable lies on a rim's outer row (LoopOptions::threshold: on blue noise
// the rim's own points score 0.85-1, the row a spacing inside 0.55-0.75).
constexpr double kRimRowProbability = 0.85;
// After a loop is taken, candidates within this many spacings of it leave the band (its inner
// rows), so that a band holding two loops yields both and a loop is found once. Candidates
// facing the other way stay: the rim of another hole across a strip of surface this narrow.
constexpr double kPeelRadius = 2.0;
// Seeds tried per band that fail to close before the rest of the band is given up: every seed
// (a failed one only claims its own surroundings), so that a band whose first seeds trace loops
// through bridges still yields the rim further along it.
constexpr int kMaxFailures = std::numeric_limits<int>::max();
constexpr double kRimMargin = 0.25;
// A loop point between two loop points at most kDentChord spacings apart that lies more than
// kDentDepth spacings behind (inward of) their chord is a dent of the sampling and is dropped.
// (The tip of a hole's arm with a radius of curvature of 1.4 spacings, the sharpest in the
// tests, is 0.36 spacings behind a chord of 2 spacings: it is kept.)
constexpr double kDentChord = 3.2;
constexpr double kDentDepth = 0.4;

Eigen::Vector3d position(const RowMatrixX3f& points, PointIndex index) {
    return points.row(index).cast<double>().transpose();
}

/// Lexicographic order of positions: an order-independent tie break.
bool lexicographicLess(const RowMatrixX3f& points, PointIndex a, PointIndex b) {
    for (int c = 0; c < 3; ++c) {
        if (points(a, c) != points(b, c)) return points(a, c) < points(b, c);
    }
    return a < b;
}

double loopDiameter(const RowMatrixX3f& points, const std::vector<PointIndex>& loop) {
    auto farthest = [&](PointIndex from) {
        double best = -1.0;
        PointIndex which = from;
        for (PointIndex q : loop) {
            const double d = (points.row(from) - points.row(q)).squaredNorm();
            if (d > best) best = d, which = q;
        }
        return std::make_pair(which, std::sqrt(best));
    };
    double diameter = 0.0;
    if (loop.size() <= kExactDiameterPoints) {
        for (PointIndex p : loop) diameter = std::max(diameter, farthest(p).second);
        return diameter;
    }
    // Repeated farthest-point sweeps: exact for convex loops, a close lower bound otherwise.
    PointIndex from = loop.front();
    for (int sweep = 0; sweep < 6; ++sweep) {
        const auto [to, d] = farthest(from);
        diameter = std::max(diameter, d);
        from = to;
    }
    return diameter;
}

HoleLoop describeLoop(const std::vector<int32_t>& candidates, const CandidateGraph& graph, const RowMatrixX3f& points) {
    HoleLoop loop;
    loop.points.reserve(candidates.size());
    for (int32_t c : candidates) {
        loop.points.push_back(graph.point[c]);
        loop.meanProbability += graph.probability[c];
        loop.spacing += graph.spacing[c];
    }
    const double count = static_cast<double>(candidates.size());
    loop.meanProbability /= count;
    loop.spacing /= count;
    for (PointIndex p : loop.points) loop.centroid += position(points, p);
    loop.centroid /= count;
    Eigen::Vector3d vectorArea = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < loop.points.size(); ++i) {
        const Eigen::Vector3d a = position(points, loop.points[i]) - loop.centroid;
        const Eigen::Vector3d b = position(points, loop.points[(i + 1) % loop.points.size()]) - loop.centroid;
        loop.perimeter += (b - a).norm();
        vectorArea += 0.5 * a.cross(b);
    }
    loop.area = vectorArea.norm();
    if (loop.area > 0.0) loop.normal = vectorArea / loop.area;
    loop.diameter = loopDiameter(points, loop.points);
    return loop;
}

/// Finds the loops of one band by repeated gate-cut shortest cycles (see extractBoundaryLoops).
class BandPeeler {
  public:
    BandPeeler(const CandidateGraph& graph, const RowMatrixX3f& points, const RowMatrixX3f& normals,
               const LoopOptions& options, const std::function<bool(HoleLoop&)>& covered)
        : graph_(graph),
          points_(points),
          normals_(normals),
          options_(options),
          covered_(covered),
          alive_(graph.size(), 0),
          inLoop_(graph.size(), 0),
          claimedBy_(graph.size(), -1),
          distance_(graph.size(), kInfinity),
          geodesic_(graph.size(), kInfinity),
          previous_(graph.size(), -1) {}

    /// Loops of the band with these candidates (described: describeLoop).
    std::vector<HoleLoop> peel(const std::vector<int32_t>& band) {
        std::size_t aliveCount = 0;  // strong candidates alive: only they seed loops
        for (int32_t c : band) {
            alive_[c] = 1;
            if (strong(c)) ++aliveCount;
        }
        std::vector<HoleLoop> loops;
        int failures = 0;
        while (aliveCount >= static_cast<std::size_t>(std::max(options_.minPoints, 3)) && failures < kMaxFailures) {
            const int32_t seed = bestSeed(band);
            // A narrow hole may be cut twice by the wide gate: then there is no path, or the path
            // runs round something else and fails the checks. Retry with a narrower gate, and
            // after a failed path only from a seed on a rim's outer row (a band's inner rows and
            // creases score lower, and narrow loops through them are the sampling's own gaps).
            const int32_t loopId = static_cast<int32_t>(loops.size());
            std::vector<int32_t> loop;
            std::optional<HoleLoop> found;
            for (const double gate : {kGateRadius, 0.5 * kGateRadius}) {
                loop = traceLoop(seed, gate);
                if (!loop.empty()) keepToTheRim(loop);
                if (!loop.empty() && acceptable(loop)) {
                    HoleLoop described = describeLoop(loop, graph_, points_);
                    if (!covered_ || !covered_(described)) found = std::move(described);
                }
                if (found || (!loop.empty() && graph_.probability[seed] < kRimRowProbability)) break;
            }
            if (found) {
                aliveCount -= claimAround(loop, loopId);
                loops.push_back(std::move(*found));
            } else {
                ++failures;
                aliveCount -= claimAround({seed}, -2);
            }
        }
        for (int32_t c : band) alive_[c] = 0;
        return loops;
    }

  private:
    bool strong(int32_t c) const { return static_cast<std::size_t>(c) < graph_.strongCount; }

    /// Whether two candidates' inward directions point apart: the rims of two holes either side
    /// of a narrow strip of surface, not two rows of one rim's band.
    bool facesAway(int32_t a, int32_t b) const { return graph_.inward.row(a).dot(graph_.inward.row(b)) < 0.0f; }

    int32_t bestSeed(const std::vector<int32_t>& band) const {
        int32_t best = -1;
        for (int32_t c : band) {
            if (!alive_[c] || !strong(c)) continue;
            if (best < 0 || graph_.probability[c] > graph_.probability[best] ||
                (graph_.probability[c] == graph_.probability[best] &&
                 lexicographicLess(points_, graph_.point[c], graph_.point[best])))
                best = c;
        }
        return best;
    }

    /// The direction across which the gate plane is laid: along the rim at the seed.
    Eigen::Vector3d gateNormal(int32_t seed, const std::vector<int32_t>& near) const {
        const PointIndex p = graph_.point[seed];
        const Eigen::Vector3d normal = normals_.row(p).cast<double>().transpose();
        const Eigen::Vector3d inward = graph_.inward.row(seed).cast<double>().transpose();
        Eigen::Vector3d along = normal.cross(inward);
        if (along.norm() > 1e-6) return along.normalized();
        // No inward direction: the band's principal direction near the seed.
        std::vector<PointIndex> members;
        members.reserve(near.size());
        for (int32_t c : near) members.push_back(graph_.point[c]);
        return principalAxes(points_, members.data(), members.size()).axes.col(2);
    }

    using Entry = std::pair<double, int32_t>;
    using MinQueue = std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>>;

    /// The gate of a seed: the plane through it whose normal runs along the rim, cutting the
    /// band within `radius` (geodesic, along the band) of the seed.
    struct Gate {
        Eigen::Vector3d origin, along;
        double radius;
    };

    int8_t sideOf(const Gate& gate, int32_t c) const {
        return (position(points_, graph_.point[c]) - gate.origin).dot(gate.along) >= 0.0 ? 1 : -1;
    }
    bool crossesGate(const Gate& gate, int32_t a, int32_t b) const {
        if (std::min(geodesic_[a], geodesic_[b]) >= gate.radius) return false;
        return sideOf(gate, a) != sideOf(gate, b);
    }

    /// Geodesic distance along the band from the seed (into geodesic_), up to `limit`; returns
    /// the candidates reached, nearest first.
    std::vector<int32_t> geodesicNear(int32_t seed, double limit) {
        std::vector<int32_t> near;
        MinQueue queue;
        geodesic_[seed] = 0.0;
        queue.push({0.0, seed});
        touchedGeodesic_.push_back(seed);
        while (!queue.empty()) {
            const auto [d, a] = queue.top();
            queue.pop();
            if (d > geodesic_[a]) continue;
            near.push_back(a);
            if (d > limit) break;
            for (int64_t e = graph_.offsets[a]; e < graph_.offsets[a + 1]; ++e) {
                const int32_t b = graph_.targets[e];
                if (!alive_[b]) continue;
                const double candidate = d + graph_.length[e];
                if (candidate < geodesic_[b]) {
                    if (geodesic_[b] == kInfinity) touchedGeodesic_.push_back(b);
                    geodesic_[b] = candidate;
                    queue.push({candidate, b});
                }
            }
        }
        return near;
    }

    /// Dijkstra from the seed, leaving to the + side of the gate and not crossing it elsewhere:
    /// the last candidate (on the - side) of the cheapest way back to the seed, or -1; the path
    /// is in previous_.
    int32_t cheapestReturn(int32_t seed, const Gate& gate) {
        MinQueue queue;
        distance_[seed] = 0.0;
        touchedDistance_.push_back(seed);
        queue.push({0.0, seed});
        double bestTotal = kInfinity;
        int32_t bestLast = -1;
        while (!queue.empty()) {
            const auto [d, a] = queue.top();
            queue.pop();
            if (d > distance_[a]) continue;
            if (d >= bestTotal) break;
            for (int64_t e = graph_.offsets[a]; e < graph_.offsets[a + 1]; ++e) {
                const int32_t b = graph_.targets[e];
                if (!alive_[b]) continue;
                if (a == seed) {
                    if (sideOf(gate, b) < 0) continue;
                } else if (b == seed) {
                    if (sideOf(gate, a) < 0 && d + graph_.cost[e] < bestTotal) {
                        bestTotal = d + graph_.cost[e];
                        bestLast = a;
                    }
                    continue;
                } else if (crossesGate(gate, a, b)) {
                    continue;
                }
                const double candidate = d + graph_.cost[e];
                if (candidate < distance_[b]) {
                    if (distance_[b] == kInfinity) touchedDistance_.push_back(b);
                    distance_[b] = candidate;
                    previous_[b] = a;
                    queue.push({candidate, b});
                }
            }
        }
        return bestLast;
    }

    /// The cheapest cycle through the seed that crosses its gate once, or empty.
    std::vector<int32_t> traceLoop(int32_t seed, double gateRadius) {
        const double gate = gateRadius * graph_.spacing[seed];
        const double link = options_.linkRadius * graph_.spacing[seed];
        const std::vector<int32_t> near = geodesicNear(seed, gate + link);
        const Gate plane{position(points_, graph_.point[seed]), gateNormal(seed, near), gate};
        const int32_t last = cheapestReturn(seed, plane);
        std::vector<int32_t> loop;
        if (last >= 0) {
            for (int32_t c = last; c != seed; c = previous_[c]) loop.push_back(c);
            loop.push_back(seed);
            std::reverse(loop.begin(), loop.end());
        }
        resetScratch();
        return loop;
    }

    /// Moves the loop onto the outermost row: a loop point b (between a and c) is replaced by
    /// the band's point d that is linked to a, b and c and lies farther out, towards the missing
    /// surface (against the inward directions), by more than a quarter spacing. The cheapest
    /// path can step one row in where the outer row has a longer hop; this takes the outer
    /// point back. Only points closer to the hole than b qualify, and inside the hole there
    /// are none, so the tip of a hole's arm is kept; d must face the same way as b (not the
    /// far side of a narrow hole). A few passes, in loop order (deterministic).
    void keepToTheRim(std::vector<int32_t>& loop) {
        std::size_t m = loop.size();
        if (m < 3) return;
        for (int32_t c : loop) inLoop_[c] = 1;
        auto limit = [&](int32_t a, int32_t b) { return linkLimit(options_, graph_.spacing[a], graph_.spacing[b]); };
        auto linked = [&](int32_t a, int32_t b) {
            return (position(points_, graph_.point[a]) - position(points_, graph_.point[b])).norm() <= limit(a, b);
        };
        auto inward = [&](int32_t c) -> Eigen::Vector3d { return graph_.inward.row(c).cast<double>().transpose(); };
        for (int pass = 0; pass < kRimPasses; ++pass) {
            bool changed = false;
            for (std::size_t i = 0; i < m; ++i) {
                const int32_t a = loop[(i + m - 1) % m], b = loop[i], c = loop[(i + 1) % m];
                const Eigen::Vector3d n = normals_.row(graph_.point[b]).cast<double>().transpose();
                Eigen::Vector3d out = -(inward(a) + inward(b) + inward(c));
                out -= out.dot(n) * n;  // in b's tangent plane (n may be zero: then as it is)
                if (!(out.norm() > 1e-6)) continue;
                out.normalize();
                const Eigen::Vector3d pb = position(points_, graph_.point[b]);
                const double margin = kRimMargin * graph_.spacing[b];
                int32_t best = -1;
                double bestGain = margin;
                for (int64_t e = graph_.offsets[b]; e < graph_.offsets[b + 1]; ++e) {
                    const int32_t d = graph_.targets[e];
                    if (!alive_[d] || inLoop_[d]) continue;
                    const double gain = (position(points_, graph_.point[d]) - pb).dot(out);
                    if (gain < bestGain) continue;
                    if (best >= 0 && gain == bestGain &&
                        !lexicographicLess(points_, graph_.point[d], graph_.point[best]))
                        continue;
                    if (inward(d).dot(inward(b)) <= 0.0) continue;
                    if (!linked(a, d) || !linked(d, c)) continue;
                    best = d;
                    bestGain = gain;
                }
                if (best >= 0) {
                    inLoop_[b] = 0;
                    inLoop_[best] = 1;
                    loop[i] = best;
                    changed = true;
                    continue;
                }
                // No outer point: b may be a dent (a point a row in, between two rim points
                // that are close enough to be joined directly). Then it is dropped.
                if (loop.size() <= static_cast<std::size_t>(std::max(options_.minPoints, 3))) continue;
                const Eigen::Vector3d pa = position(points_, graph_.point[a]), pc = position(points_, graph_.point[c]);
                const Eigen::Vector3d chord = pc - pa;
                if (!(chord.norm() <= std::min(limit(a, c), kDentChord * graph_.spacing[b]))) continue;
                const double t = std::clamp((pb - pa).dot(chord) / std::max(1e-30, chord.squaredNorm()), 0.0, 1.0);
                if ((pa + t * chord - pb).dot(out) > kDentDepth * graph_.spacing[b]) {
                    inLoop_[b] = 0;
                    loop.erase(loop.begin() + static_cast<std::ptrdiff_t>(i));
                    m = loop.size();
                    --i;
                    changed = true;
                }
            }
            if (!changed) break;
        }
        for (int32_t c : loop) inLoop_[c] = 0;
    }

    void resetScratch() {
        for (int32_t c : touchedGeodesic_) geodesic_[c] = kInfinity;
        for (int32_t c : touchedDistance_) {
            distance_[c] = kInfinity;
            previous_[c] = -1;
        }
        touchedGeodesic_.clear();
        touchedDistance_.clear();
    }

    /// Noise and duplicate checks of a traced loop.
    bool acceptable(const std::vector<int32_t>& loop) const {
        if (loop.size() < static_cast<std::size_t>(std::max(options_.minPoints, 3))) return false;
        // Bridges close a rim's gaps; a loop made mostly of them is no rim.
        const auto strongPoints = std::count_if(loop.begin(), loop.end(), [&](int32_t c) { return strong(c); });
        if (2 * static_cast<std::size_t>(strongPoints) <= loop.size()) return false;
        // The perimeter in the loop's coarsest local spacing: a gap of the sampling is as large
        // as the sparsest sampling around it makes it (a loop where a dense region meets a
        // sparse one is a gap of the sparse side).
        double perimeter = 0.0, spacing = 0.0;
        for (std::size_t i = 0; i < loop.size(); ++i) {
            const int32_t a = loop[i], b = loop[(i + 1) % loop.size()];
            perimeter += (position(points_, graph_.point[a]) - position(points_, graph_.point[b])).norm();
            spacing = std::max(spacing, static_cast<double>(graph_.spacing[a]));
        }
        if (perimeter < options_.minPerimeter * spacing) return false;
        // A loop that mostly runs beside one found before, facing the same way (an inner row of
        // its band), is the same boundary again.
        std::size_t shadowed = 0;
        for (int32_t a : loop) {
            for (int64_t e = graph_.offsets[a]; e < graph_.offsets[a + 1]; ++e) {
                if (claimedBy_[graph_.targets[e]] >= 0 && !facesAway(a, graph_.targets[e])) {
                    ++shadowed;
                    break;
                }
            }
        }
        return 2 * shadowed < loop.size();
    }

    /// Removes from the band the loop's candidates and those within kPeelRadius spacings of them
    /// that face the same way (not facesAway); returns how many of them were strong.
    std::size_t claimAround(const std::vector<int32_t>& loop, int32_t loopId) {
        std::size_t removed = 0;
        auto claim = [&](int32_t c) {
            if (!alive_[c]) return;
            alive_[c] = 0;
            claimedBy_[c] = loopId;
            if (strong(c)) ++removed;
        };
        for (int32_t a : loop) {
            const double peel = kPeelRadius * graph_.spacing[a];
            claim(a);
            for (int64_t e = graph_.offsets[a]; e < graph_.offsets[a + 1]; ++e)
                if (graph_.length[e] <= peel && !facesAway(a, graph_.targets[e])) claim(graph_.targets[e]);
        }
        return removed;
    }

    const CandidateGraph& graph_;
    const RowMatrixX3f& points_;
    const RowMatrixX3f& normals_;
    const LoopOptions& options_;
    const std::function<bool(HoleLoop&)>& covered_;  ///< may be empty
    std::vector<uint8_t> alive_;
    std::vector<uint8_t> inLoop_;     ///< scratch of keepToTheRim
    std::vector<int32_t> claimedBy_;  ///< loop that peeled the candidate (-2: a failed seed)
    std::vector<double> distance_, geodesic_;
    std::vector<int32_t> previous_;
    std::vector<int32_t> touchedGeodesic_, touchedDistance_;
};

}  // namespace

std::vector<HoleLoop> extractBoundaryLoops(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                                           double spacing, const LoopOptions& options, Interrupter* interrupter,
                                           const std::function<bool(HoleLoop&)>& covered) {
    const RowMatrixX3f& points = tree.points();
    if (field.probability.size() != tree.size() || field.nearestDistance.size() != tree.size())
        throw InputError("boundary loops: the boundary field does not match the cloud");
    if (normals.rows() != points.rows())
        throw InputError("boundary loops: " + std::to_string(normals.rows()) + " normals for " +
                         std::to_string(points.rows()) + " points");
    if (!(options.linkRadius > 0)) throw InputError("boundary loops: the link radius must be positive");

    StageScope stage(interrupter, "boundary loops");
    const CandidateGraph graph = buildCandidateGraph(tree, normals, field, spacing, options);
    throwIfInterrupted(interrupter, 20);
    const std::vector<std::vector<int32_t>> components = bands(graph);

    BandPeeler peeler(graph, points, normals, options, covered);
    std::vector<HoleLoop> loops;
    std::size_t processed = 0;
    for (const std::vector<int32_t>& band : components) {
        processed += band.size();
        if (band.size() < static_cast<std::size_t>(options.minPoints)) continue;
        throwIfInterrupted(interrupter, static_cast<int>(20 + 80 * processed / std::max<std::size_t>(1, graph.size())));
        for (HoleLoop& loop : peeler.peel(band)) loops.push_back(std::move(loop));
    }

    // Largest first; ties by centroid so that the ids do not depend on the point order.
    std::sort(loops.begin(), loops.end(), [](const HoleLoop& a, const HoleLoop& b) {
        if (a.perimeter != b.perimeter) return a.perimeter > b.perimeter;
        return std::lexicographical_compare(a.centroid.data(), a.centroid.data() + 3, b.centroid.data(),
                                            b.centroid.data() + 3);
    });
    for (std::size_t i = 0; i < loops.size(); ++i) loops[i].id = static_cast<int32_t>(i);
    return loops;
}

std::vector<int32_t> selectHoles(const std::vector<HoleLoop>& loops, const RowMatrixX3f& points,
                                 const HoleFilter& filter) {
    std::unique_ptr<KdTree> touchTree;
    if (!filter.touching.empty()) {
        RowMatrixX3f touched(static_cast<Eigen::Index>(filter.touching.size()), 3);
        for (std::size_t i = 0; i < filter.touching.size(); ++i) {
            const PointIndex p = filter.touching[i];
            if (p < 0 || p >= points.rows())
                throw InputError("select holes: point index " + std::to_string(p) + " out of range [0, " +
                                 std::to_string(points.rows()) + ")");
            touched.row(static_cast<Eigen::Index>(i)) = points.row(p);
        }
        touchTree = std::make_unique<KdTree>(touched);
    }
    const float touch2 = static_cast<float>(filter.touchRadius * filter.touchRadius);
    std::vector<int32_t> selected;
    for (const HoleLoop& loop : loops) {
        if (loop.isBorder ? !filter.borders : !filter.holes) continue;
        if (loop.diameter < filter.minDiameter || loop.diameter > filter.maxDiameter) continue;
        const int count = static_cast<int>(loop.points.size());
        if (count < filter.minPoints || count > filter.maxPoints) continue;
        if (touchTree) {
            bool touches = false;
            for (PointIndex p : loop.points) {
                if (touchTree->nearest(points.row(p).transpose()).second <= touch2) {
                    touches = true;
                    break;
                }
            }
            if (!touches) continue;
        }
        selected.push_back(loop.id);
    }
    std::sort(selected.begin(), selected.end());
    return selected;
}

std::vector<int32_t> holeIdsPerPoint(const std::vector<HoleLoop>& loops, std::size_t pointCount) {
    std::vector<int32_t> ids(pointCount, -1);
    for (const HoleLoop& loop : loops)
        for (PointIndex p : loop.points)
            if (p >= 0 && static_cast<std::size_t>(p) < pointCount) ids[p] = loop.id;
    return ids;
}

}  // namespace mend
