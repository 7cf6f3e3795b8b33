"""Physical subsystems as Drake LeafSystems and MultibodyPlant builders."""
