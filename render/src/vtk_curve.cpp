#include "vtk_curve.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace wvol::render::detail {
namespace {

// The value between nodes a and b at u = (x - a.x) / (b.x - a.x) in [0, 1], as VTK's
// GetTable computes it: u is first remapped piecewise linearly so that the midpoint goes
// to 0.5; sharpness 0 then interpolates linearly, sharpness 1 steps at the midpoint, and
// in between a Hermite curve (both end slopes (1 - sharpness) * (y2 - y1)) runs on a
// parameter pushed towards 0 and 1 by the power 1 + 10 * sharpness. It passes through
// (y1 + y2) / 2 at the midpoint and is monotonic, so VTK's final clamp to [y1, y2] (to
// [0, 1] for colour) never acts; it is kept for fidelity.
template <size_t K>
std::array<double, K> vtk_curve(const Node<K>& a, const Node<K>& b, double u) {
    const double mid = std::clamp(a.midpoint, 0.00001, 0.99999);
    const double sharp = a.sharpness;
    double s = u < mid ? 0.5 * u / mid : 0.5 + 0.5 * (u - mid) / (1.0 - mid);
    if (sharp > 0.99) return s < 0.5 ? a.y : b.y;
    std::array<double, K> out;
    if (sharp < 0.01) {
        for (size_t j = 0; j < K; ++j) out[j] = (1 - s) * a.y[j] + s * b.y[j];
        return out;
    }
    if (s < 0.5) {
        s = 0.5 * std::pow(s * 2, 1.0 + 10 * sharp);
    } else if (s > 0.5) {
        s = 1.0 - 0.5 * std::pow((1.0 - s) * 2, 1.0 + 10 * sharp);
    }
    const double ss = s * s, sss = ss * s;
    const double h1 = 2 * sss - 3 * ss + 1;
    const double h2 = -2 * sss + 3 * ss;
    const double h3 = sss - 2 * ss + s;
    const double h4 = sss - ss;
    for (size_t j = 0; j < K; ++j) {
        const double t = (1.0 - sharp) * (b.y[j] - a.y[j]);
        const double v = h1 * a.y[j] + h2 * b.y[j] + h3 * t + h4 * t;
        out[j] = std::clamp(v, std::min(a.y[j], b.y[j]), std::max(a.y[j], b.y[j]));
    }
    return out;
}

// Piecewise-linear approximation of a VTK function. The midpoint is always a break
// (the remap has a kink there, and sharpness 1 steps there: two points at one x); each
// half of a curved segment starts as 8 pieces, and a piece is halved while the curve
// strays more than kTolerance from its chord at 1/4, 1/2 or 3/4 of it. The curve is
// smooth within each half, so this keeps the error near kTolerance (the tests check
// < 2e-4 against VTK's formula on a dense grid).
constexpr double kTolerance = 1e-4;
constexpr int kMaxDepth = 8;  // at most 2 * 8 * 256 pieces per segment

template <size_t K>
class Expander {
public:
    std::vector<Point<K>> run(const std::vector<Node<K>>& nodes) {
        out_.clear();
        push(nodes.front().x, nodes.front().y);
        for (size_t i = 0; i + 1 < nodes.size(); ++i) segment(nodes[i], nodes[i + 1]);
        return std::move(out_);
    }

private:
    void push(double x, const std::array<double, K>& y) {
        if (!out_.empty() && out_.back().x == x && out_.back().y == y) return;
        out_.push_back({x, y});
    }

    void segment(const Node<K>& a, const Node<K>& b) {
        if (b.x == a.x || a.y == b.y) {  // a jump, or flat whatever the shape
            push(b.x, b.y);
            return;
        }
        a_ = &a;
        b_ = &b;
        const double mid = std::clamp(a.midpoint, 0.00001, 0.99999);
        if (a.sharpness > 0.99) {
            push(x_at(mid), a.y);
            push(x_at(mid), b.y);
        } else if (a.sharpness < 0.01) {
            if (mid != 0.5) push(x_at(mid), vtk_curve(a, b, mid));
        } else {
            const double bounds[3] = {0.0, mid, 1.0};
            for (int h = 0; h < 2; ++h) {
                const double u0 = bounds[h], u1 = bounds[h + 1];
                // The end nodes' own values, not the formula's rounding of them.
                std::array<double, K> f0 = h == 0 ? a.y : vtk_curve(a, b, u0);
                for (int j = 1; j <= 8; ++j) {
                    const double uj = j == 8 ? u1 : u0 + (u1 - u0) * j / 8.0;
                    const std::array<double, K> fj = h == 1 && j == 8 ? b.y : vtk_curve(a, b, uj);
                    refine(u0 + (u1 - u0) * (j - 1) / 8.0, f0, uj, fj, 0);
                    f0 = fj;
                }
            }
        }
        push(b.x, b.y);
    }

    void refine(double u0, const std::array<double, K>& f0, double u1, const std::array<double, K>& f1,
                int depth) {
        bool fine = true;
        if (depth < kMaxDepth) {
            for (double q : {0.25, 0.5, 0.75}) {
                const std::array<double, K> f = vtk_curve(*a_, *b_, u0 + q * (u1 - u0));
                for (size_t j = 0; j < K; ++j) {
                    if (std::abs(f[j] - (f0[j] + q * (f1[j] - f0[j]))) > kTolerance) fine = false;
                }
            }
        }
        if (fine) {
            push(x_at(u1), f1);
            return;
        }
        const double um = 0.5 * (u0 + u1);
        const std::array<double, K> fm = vtk_curve(*a_, *b_, um);
        refine(u0, f0, um, fm, depth + 1);
        refine(um, fm, u1, f1, depth + 1);
    }

    double x_at(double u) const { return u >= 1.0 ? b_->x : a_->x + u * (b_->x - a_->x); }

    const Node<K>* a_ = nullptr;
    const Node<K>* b_ = nullptr;
    std::vector<Point<K>> out_;
};

}  // namespace

template <size_t K>
std::array<double, K> vtk_value(const std::vector<Node<K>>& nodes, double x) {
    if (x <= nodes.front().x) return nodes.front().y;
    for (size_t i = 1; i < nodes.size(); ++i) {
        if (x <= nodes[i].x) {
            const Node<K>& a = nodes[i - 1];
            const Node<K>& b = nodes[i];
            return b.x > a.x ? vtk_curve(a, b, (x - a.x) / (b.x - a.x)) : b.y;
        }
    }
    return nodes.back().y;
}

template std::array<double, 1> vtk_value<1>(const std::vector<Node<1>>&, double);

void set_color(TransferFunction& tf, const std::vector<Node<3>>& nodes) {
    tf.color.clear();
    for (const Point<3>& p : Expander<3>().run(nodes)) tf.color.push_back({p.x, p.y[0], p.y[1], p.y[2]});
}

void set_opacity(TransferFunction& tf, const std::vector<Node<1>>& nodes) {
    tf.opacity.clear();
    for (const Point<1>& p : Expander<1>().run(nodes)) tf.opacity.push_back({p.x, p.y[0]});
}

}  // namespace wvol::render::detail
