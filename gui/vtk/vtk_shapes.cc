#include "gui/vtk/vtk_shapes.h"

#include <cmath>

#include <Eigen/Eigenvalues>
#include <vtkActor.h>
#include <vtkArrowSource.h>
#include <vtkCellArray.h>
#include <vtkCubeSource.h>
#include <vtkCylinderSource.h>
#include <vtkDiskSource.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkOutlineSource.h>
#include <vtkPlaneSource.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkSphereSource.h>
#include <vtkUnsignedCharArray.h>

namespace anthesis::gui {

namespace {

vtkSmartPointer<vtkActor> ActorFor(vtkAlgorithm* source, const Rgb& colour) {
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(source->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(colour[0], colour[1], colour[2]);
  return actor;
}

vtkSmartPointer<vtkActor> ActorFor(vtkPolyData* data, const Rgb& colour) {
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(data);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(colour[0], colour[1], colour[2]);
  return actor;
}

void SetMatrix(vtkActor* actor, const Eigen::Matrix4d& m) {
  vtkNew<vtkMatrix4x4> matrix;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) matrix->SetElement(r, c, m(r, c));
  }
  actor->SetUserMatrix(matrix);
}

// Two unit vectors completing `axis` (unit) to a right-handed orthonormal basis.
void CompleteBasis(const Eigen::Vector3d& axis, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d helper =
      std::abs(axis.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *u = helper.cross(axis).normalized();
  *v = axis.cross(*u);
}

}  // namespace

vtkSmartPointer<vtkActor> MakeBoxOutline(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                                         const Rgb& colour, double line_width) {
  vtkNew<vtkOutlineSource> outline;
  outline->SetBounds(min.x(), max.x(), min.y(), max.y(), min.z(), max.z());
  auto actor = ActorFor(outline, colour);
  actor->GetProperty()->SetLineWidth(static_cast<float>(line_width));
  actor->GetProperty()->LightingOff();
  return actor;
}

vtkSmartPointer<vtkActor> MakeSolidBox(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                                       const Rgb& colour, double opacity) {
  vtkNew<vtkCubeSource> cube;
  cube->SetBounds(min.x(), max.x(), min.y(), max.y(), min.z(), max.z());
  auto actor = ActorFor(cube, colour);
  actor->GetProperty()->SetOpacity(opacity);
  return actor;
}

vtkSmartPointer<vtkActor> MakeGrid(const Eigen::Vector2d& centre, double half_extent, double spacing,
                                   double height, const Rgb& colour) {
  vtkNew<vtkPlaneSource> plane;
  plane->SetOrigin(centre.x() - half_extent, centre.y() - half_extent, height);
  plane->SetPoint1(centre.x() + half_extent, centre.y() - half_extent, height);
  plane->SetPoint2(centre.x() - half_extent, centre.y() + half_extent, height);
  const int cells = std::max(1, static_cast<int>(std::round(2.0 * half_extent / spacing)));
  plane->SetResolution(cells, cells);
  auto actor = ActorFor(plane, colour);
  actor->GetProperty()->SetRepresentationToWireframe();
  actor->GetProperty()->LightingOff();
  actor->GetProperty()->SetOpacity(0.6);
  actor->PickableOff();
  return actor;
}

std::vector<vtkSmartPointer<vtkActor>> MakeAxes(const Eigen::Isometry3d& frame, double length) {
  std::vector<vtkSmartPointer<vtkActor>> actors;
  const Rgb colours[3] = {{0.90, 0.25, 0.25}, {0.30, 0.85, 0.30}, {0.30, 0.45, 0.95}};
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Vector3d from = frame.translation();
    const Eigen::Vector3d to = frame * (Eigen::Vector3d::Unit(axis) * length);
    actors.push_back(MakeArrow(from, to, colours[axis], 0.04));
  }
  return actors;
}

vtkSmartPointer<vtkActor> MakeDisc(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal,
                                   double radius, const Rgb& colour, double opacity) {
  vtkNew<vtkDiskSource> disk;
  disk->SetInnerRadius(0.0);
  disk->SetOuterRadius(radius);
  disk->SetCircumferentialResolution(32);
  auto actor = ActorFor(disk, colour);
  actor->GetProperty()->SetOpacity(opacity);
  Eigen::Vector3d n = normal.norm() > 1e-9 ? normal.normalized() : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d u, v;
  CompleteBasis(n, &u, &v);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 0) = u;
  m.block<3, 1>(0, 1) = v;
  m.block<3, 1>(0, 2) = n;
  m.block<3, 1>(0, 3) = centre;
  SetMatrix(actor, m);
  return actor;
}

vtkSmartPointer<vtkActor> MakeArrow(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                    const Rgb& colour, double shaft_radius_fraction) {
  vtkNew<vtkArrowSource> arrow;
  arrow->SetShaftRadius(shaft_radius_fraction);
  arrow->SetTipRadius(shaft_radius_fraction * 2.8);
  arrow->SetTipLength(0.25);
  arrow->SetShaftResolution(12);
  arrow->SetTipResolution(16);
  auto actor = ActorFor(arrow, colour);
  const Eigen::Vector3d d = to - from;
  const double length = d.norm();
  Eigen::Vector3d x = length > 1e-9 ? Eigen::Vector3d(d / length) : Eigen::Vector3d::UnitX();
  Eigen::Vector3d u, v;
  CompleteBasis(x, &u, &v);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 0) = x * length;
  m.block<3, 1>(0, 1) = u * length;
  m.block<3, 1>(0, 2) = v * length;
  m.block<3, 1>(0, 3) = from;
  SetMatrix(actor, m);
  return actor;
}

vtkSmartPointer<vtkActor> MakeEllipsoid(const Eigen::Vector3d& centre, const Eigen::Matrix3d& shape,
                                        const Rgb& colour, double opacity) {
  vtkNew<vtkSphereSource> sphere;
  sphere->SetRadius(1.0);
  sphere->SetThetaResolution(20);
  sphere->SetPhiResolution(12);
  auto actor = ActorFor(sphere, colour);
  actor->GetProperty()->SetOpacity(opacity);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(0.5 * (shape + shape.transpose()));
  Eigen::Vector3d radii = solver.eigenvalues().cwiseMax(1e-6).cwiseSqrt();
  Eigen::Matrix3d axes = solver.eigenvectors();
  if (axes.determinant() < 0) axes.col(0) = -axes.col(0);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 3>(0, 0) = axes * radii.asDiagonal();
  m.block<3, 1>(0, 3) = centre;
  SetMatrix(actor, m);
  return actor;
}

vtkSmartPointer<vtkActor> MakeCylinder(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                       double radius, const Rgb& colour) {
  vtkNew<vtkCylinderSource> cylinder;
  cylinder->SetRadius(radius);
  cylinder->SetHeight(1.0);
  cylinder->SetResolution(16);
  auto actor = ActorFor(cylinder, colour);
  const Eigen::Vector3d d = to - from;
  const double length = d.norm();
  const Eigen::Vector3d y = length > 1e-9 ? Eigen::Vector3d(d / length) : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d u, v;
  CompleteBasis(y, &u, &v);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 0) = u;
  m.block<3, 1>(0, 1) = y * std::max(length, 1e-6);  // the source's axis is y, height 1
  m.block<3, 1>(0, 2) = -v;
  m.block<3, 1>(0, 3) = 0.5 * (from + to);
  SetMatrix(actor, m);
  return actor;
}

vtkSmartPointer<vtkActor> MakeSphere(const Eigen::Vector3d& centre, double radius, const Rgb& colour) {
  vtkNew<vtkSphereSource> sphere;
  sphere->SetCenter(centre.x(), centre.y(), centre.z());
  sphere->SetRadius(radius);
  sphere->SetThetaResolution(16);
  sphere->SetPhiResolution(12);
  return ActorFor(sphere, colour);
}

vtkSmartPointer<vtkActor> MakeFrustum(const Eigen::Vector3d& apex,
                                      const std::array<Eigen::Vector3d, 4>& corner_rays,
                                      double depth, const Rgb& colour) {
  vtkNew<vtkPoints> points;
  points->InsertNextPoint(apex.data());
  for (const auto& ray : corner_rays) {
    // Cut each ray where its depth along the optical axis (the rays' mean) reaches `depth`.
    const Eigen::Vector3d p = apex + ray.normalized() * depth;
    points->InsertNextPoint(p.data());
  }
  vtkNew<vtkCellArray> lines;
  for (vtkIdType i = 1; i <= 4; ++i) {
    const vtkIdType spoke[2] = {0, i};
    lines->InsertNextCell(2, spoke);
    const vtkIdType rim[2] = {i, i % 4 + 1};
    lines->InsertNextCell(2, rim);
  }
  vtkNew<vtkPolyData> data;
  data->SetPoints(points);
  data->SetLines(lines);
  auto actor = ActorFor(data, colour);
  actor->GetProperty()->SetLineWidth(1.5f);
  actor->GetProperty()->LightingOff();
  return actor;
}

vtkSmartPointer<vtkActor> MakePolyline(const std::vector<Eigen::Vector3d>& pts, const Rgb& colour,
                                       double line_width) {
  vtkNew<vtkPoints> points;
  for (const auto& p : pts) points->InsertNextPoint(p.data());
  vtkNew<vtkCellArray> lines;
  if (pts.size() >= 2) {
    std::vector<vtkIdType> ids(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) ids[i] = static_cast<vtkIdType>(i);
    lines->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
  }
  vtkNew<vtkPolyData> data;
  data->SetPoints(points);
  data->SetLines(lines);
  auto actor = ActorFor(data, colour);
  actor->GetProperty()->SetLineWidth(static_cast<float>(line_width));
  actor->GetProperty()->LightingOff();
  return actor;
}

vtkSmartPointer<vtkActor> MakePointCloud(const std::vector<Eigen::Vector3f>& pts,
                                         const std::vector<std::array<unsigned char, 3>>& colours,
                                         double point_size) {
  vtkNew<vtkPoints> points;
  points->SetDataTypeToFloat();
  points->SetNumberOfPoints(static_cast<vtkIdType>(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) {
    points->SetPoint(static_cast<vtkIdType>(i), pts[i].x(), pts[i].y(), pts[i].z());
  }
  vtkNew<vtkCellArray> verts;
  verts->AllocateExact(static_cast<vtkIdType>(pts.size()), static_cast<vtkIdType>(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) {
    const vtkIdType id = static_cast<vtkIdType>(i);
    verts->InsertNextCell(1, &id);
  }
  vtkNew<vtkUnsignedCharArray> rgb;
  rgb->SetNumberOfComponents(3);
  rgb->SetName("colours");
  rgb->SetNumberOfTuples(static_cast<vtkIdType>(colours.size()));
  for (size_t i = 0; i < colours.size(); ++i) {
    rgb->SetTypedTuple(static_cast<vtkIdType>(i), colours[i].data());
  }
  vtkNew<vtkPolyData> data;
  data->SetPoints(points);
  data->SetVerts(verts);
  if (colours.size() == pts.size()) data->GetPointData()->SetScalars(rgb);
  auto actor = ActorFor(data, {0.8, 0.8, 0.8});
  actor->GetProperty()->SetPointSize(static_cast<float>(point_size));
  actor->GetProperty()->LightingOff();
  actor->PickableOff();
  return actor;
}

}  // namespace anthesis::gui
