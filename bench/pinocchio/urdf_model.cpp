#include "urdf_model.hpp"

#include <pinocchio/parsers/urdf.hpp>

pinocchio::Model loadPinocchioModel(const std::string& path) {
  pinocchio::Model model;
  pinocchio::urdf::buildModel(path, model);
  return model;
}
