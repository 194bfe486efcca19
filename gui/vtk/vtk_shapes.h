// Small VTK actor factories for the 3D scene: boxes, grids, axes, discs, arrows, ellipsoids,
// frustums, poly-lines and point clouds. World units are millimetres; colours are RGB in [0, 1].
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vtkSmartPointer.h>

class vtkActor;
class vtkProp3D;

namespace anthesis::gui {

using Rgb = std::array<double, 3>;

// Edges of an axis-aligned box.
vtkSmartPointer<vtkActor> MakeBoxOutline(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                                         const Rgb& colour, double line_width = 1.5);
// A solid axis-aligned box (gantry beams, the carriage).
vtkSmartPointer<vtkActor> MakeSolidBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                                       const Rgb& colour, double opacity = 1.0);
// A square grid in the z = height plane, centred at `centre`, with cells of `spacing`.
vtkSmartPointer<vtkActor> MakeGrid(const Eigen::Vector2d& centre, double half_extent, double spacing,
                                   double height, const Rgb& colour);
// Three arrows along the frame's x (red), y (green) and z (blue) axes.
std::vector<vtkSmartPointer<vtkActor>> MakeAxes(const Eigen::Isometry3d& frame, double length);
// A flat disc of the given radius centred at `centre` with its normal along `normal`.
vtkSmartPointer<vtkActor> MakeDisc(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal,
                                   double radius, const Rgb& colour, double opacity = 1.0);
// An arrow from `from` to `to`.
vtkSmartPointer<vtkActor> MakeArrow(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                    const Rgb& colour, double shaft_radius_fraction = 0.03);
// An ellipsoid with the given centre and covariance-like shape: axes are the eigenvectors
// of `shape`, semi-axis lengths the square roots of its eigenvalues (e.g. a 1-sigma ellipsoid
// from a 3x3 covariance in mm^2).
vtkSmartPointer<vtkActor> MakeEllipsoid(const Eigen::Vector3d& centre, const Eigen::Matrix3d& shape,
                                        const Rgb& colour, double opacity);
// A tube between two points (links of the arm).
vtkSmartPointer<vtkActor> MakeCylinder(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                       double radius, const Rgb& colour);
// A sphere.
vtkSmartPointer<vtkActor> MakeSphere(const Eigen::Vector3d& centre, double radius, const Rgb& colour);
// A camera frustum: apex at the camera, the four image corners' rays cut at `depth`.
// `corner_rays` are in the world frame (from the camera model's pixel rays).
vtkSmartPointer<vtkActor> MakeFrustum(const Eigen::Vector3d& apex,
                                      const std::array<Eigen::Vector3d, 4>& corner_rays,
                                      double depth, const Rgb& colour);
// A poly-line through the points.
vtkSmartPointer<vtkActor> MakePolyline(const std::vector<Eigen::Vector3d>& points, const Rgb& colour,
                                       double line_width = 2.5);
// Points with per-point colours (RGB 0..255), drawn as square splats of `point_size` pixels.
vtkSmartPointer<vtkActor> MakePointCloud(const std::vector<Eigen::Vector3f>& points,
                                         const std::vector<std::array<unsigned char, 3>>& colours,
                                         double point_size = 2.0);

}  // namespace anthesis::gui
