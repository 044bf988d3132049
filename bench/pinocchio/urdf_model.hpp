#pragma once
/// \file urdf_model.hpp
/// Pinocchio model from a URDF, in its own translation unit (urdf_model.cpp,
/// built against the wheel's libpinocchio_parsers) so that bench_pinocchio.cpp
/// can be compiled either against the wheel's compiled algorithms or with the
/// algorithms instantiated in place (bench_pinocchio_inline).

#include <string>

#include <pinocchio/multibody/model.hpp>

/// Load the URDF at `path` (revolute joints, fixed base).
pinocchio::Model loadPinocchioModel(const std::string& path);
