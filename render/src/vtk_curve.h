// VTK's midpoint/sharpness curves (internal to wvol_render): the nodes presets are
// written in, and their piecewise-linear approximation as a TransferFunction's points.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "wvol/render.h"

namespace wvol::render::detail {

// A node as vtkPiecewiseFunction (K = 1) and vtkColorTransferFunction (K = 3, RGB space)
// hold it: the midpoint and sharpness shape the segment from this node to the next.
template <size_t K>
struct Node {
    double x;
    std::array<double, K> y;
    double midpoint = 0.5, sharpness = 0;
};

template <size_t K>
struct Point {
    double x;
    std::array<double, K> y;
};


// VTK's function at x (constant beyond the end nodes).
template <size_t K>
std::array<double, K> vtk_value(const std::vector<Node<K>>& nodes, double x);

// tf.color and tf.opacity: the nodes' curves as piecewise-linear points, within 1e-4.
void set_color(TransferFunction& tf, const std::vector<Node<3>>& nodes);
void set_opacity(TransferFunction& tf, const std::vector<Node<1>>& nodes);

}  // namespace wvol::render::detail
