//! Option validation: every inconsistency gives its own `BuildError` variant naming the field.

use mikado::{Axis, BcSet, BuildError, Config, Liquid, MacroDof, Material, Model, Stage};

fn shear() -> Config {
    Config {
        stages: vec![Stage::simple_shear(0.5, 10)],
        ..Config::default()
    }
}

#[test]
fn a_plain_shear_is_valid() {
    shear().validate().unwrap();
    let mut c = shear();
    c.model = Model::UnitCell;
    c.validate().unwrap();
    for bc in BcSet::ALL {
        let mut c = shear();
        c.stages[0] = Stage::simple_shear(0.5, 10).bc(bc);
        c.liquid = Liquid::Incompressible { diameter: 1e-3 };
        c.validate().unwrap();
    }
    let mut c = shear();
    c.stages = vec![
        Stage::uniaxial(Axis::E2, -0.1, 5),
        Stage::simple_shear(0.5, 10),
    ];
    c.liquid = Liquid::Penalty {
        bulk_modulus: 2.15e9,
        diameter: 7e-4,
    };
    c.validate().unwrap();
}

#[test]
fn each_inconsistency_has_its_variant() {
    let check = |c: Config, pred: &dyn Fn(&BuildError) -> bool, field: &str| {
        let e = c.validate().unwrap_err();
        assert!(pred(&e), "unexpected error {e:?}");
        assert!(
            e.to_string().contains(field),
            "`{e}` does not name `{field}`"
        );
    };
    let mut c = shear();
    c.material = Material { ea: 1.0, ei: -1.0 };
    check(
        c,
        &|e| matches!(e, BuildError::Stiffness { field: "ei", .. }),
        "ei",
    );
    let mut c = shear();
    c.material = Material {
        ea: f64::NAN,
        ei: 1.0,
    };
    check(
        c,
        &|e| matches!(e, BuildError::Stiffness { field: "ea", .. }),
        "ea",
    );
    let mut c = shear();
    c.mesh.elements_per_segment = 0;
    check(
        c,
        &|e| matches!(e, BuildError::Mesh { .. }),
        "elements_per_segment",
    );
    let mut c = shear();
    c.mesh.max_element_length = Some(-0.1);
    check(
        c,
        &|e| matches!(e, BuildError::Mesh { .. }),
        "max_element_length",
    );
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let mut c = shear();
        c.mesh.min_element_bending_lengths = bad;
        check(
            c,
            &|e| matches!(e, BuildError::Mesh { .. }),
            "min_element_bending_lengths",
        );
    }
    for bad in [-0.1, 1.0, f64::NAN] {
        let mut c = shear();
        c.mesh.grading = bad;
        check(c, &|e| matches!(e, BuildError::Mesh { .. }), "grading");
    }
    let mut c = shear();
    c.mesh.max_element_fraction = Some(0.0);
    check(
        c,
        &|e| matches!(e, BuildError::Mesh { .. }),
        "max_element_fraction",
    );
    let mut c = shear();
    c.stages.clear();
    check(c, &|e| matches!(e, BuildError::NoStages), "stage");
    let mut c = shear();
    c.stages[0].steps = 0;
    check(
        c,
        &|e| matches!(e, BuildError::ZeroSteps { stage: 0, .. }),
        "steps",
    );
    let mut c = shear();
    c.stages[0] = Stage::simple_shear(f64::INFINITY, 3);
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::NonFiniteTarget {
                    dof: MacroDof::U12,
                    ..
                }
            )
        },
        "U12",
    );
    let mut c = shear();
    c.stages[0] = Stage::simple_shear(0.1, 3).target(MacroDof::U1, -50.0);
    check(
        c,
        &|e| matches!(e, BuildError::TargetOutOfRange { .. }),
        "U1",
    );
    let mut c = shear();
    c.stages[0] = Stage::simple_shear(0.1, 3).free(MacroDof::U12);
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::PrescribedAndFree {
                    dof: MacroDof::U12,
                    ..
                }
            )
        },
        "U12",
    );
    let mut c = shear();
    c.stages[0] = Stage::uniaxial(Axis::E2, 0.1, 3).bc(BcSet::Free);
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::PrescribedAndFree {
                    dof: MacroDof::U2,
                    ..
                }
            )
        },
        "U2",
    );
    let mut c = shear();
    c.model = Model::UnitCell;
    c.stages[0] = Stage::simple_shear(0.1, 3).bc(BcSet::FreeX);
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::UnitCellFreeDof {
                    dof: MacroDof::U1,
                    ..
                }
            )
        },
        "U1",
    );
    let mut c = shear();
    c.model = Model::UnitCell;
    c.stages[0] = Stage::hold("pull", 3).target(MacroDof::U2, 0.1);
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::UnitCellNormalStrain {
                    dof: MacroDof::U2,
                    ..
                }
            )
        },
        "U2",
    );
    let mut c = shear();
    c.liquid = Liquid::Penalty {
        bulk_modulus: -1.0,
        diameter: 0.0,
    };
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::Liquid {
                    field: "bulk_modulus",
                    ..
                }
            )
        },
        "bulk_modulus",
    );
    let mut c = shear();
    c.liquid = Liquid::Incompressible { diameter: f64::NAN };
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::Liquid {
                    field: "diameter",
                    ..
                }
            )
        },
        "diameter",
    );
    let mut c = shear();
    c.model = Model::UnitCell;
    c.liquid = Liquid::Incompressible { diameter: 0.0 };
    check(c, &|e| matches!(e, BuildError::LiquidNeedsRve), "rve");
    let mut c = shear();
    c.liquid = Liquid::Incompressible { diameter: 0.0 };
    c.stages[0] = Stage::hold("both", 3)
        .target(MacroDof::U1, 0.1)
        .target(MacroDof::U2, 0.1);
    check(
        c,
        &|e| matches!(e, BuildError::IncompressibleOverconstrained { .. }),
        "eps1",
    );
    let mut c = shear();
    c.solver.tolerance = 0.0;
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::Solver {
                    field: "tolerance",
                    ..
                }
            )
        },
        "tolerance",
    );
    let mut c = shear();
    c.solver.backtrack_floor = f64::NAN;
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::Solver {
                    field: "backtrack_floor",
                    ..
                }
            )
        },
        "backtrack_floor",
    );
    for t in [-1e-5, f64::NAN, f64::INFINITY] {
        let mut c = shear();
        c.solver.relaxation_threshold = t;
        check(
            c,
            &|e| {
                matches!(
                    e,
                    BuildError::Solver {
                        field: "relaxation_threshold",
                        ..
                    }
                )
            },
            "relaxation_threshold",
        );
    }
    let mut c = shear();
    c.solver.patches = 10_001;
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::Solver {
                    field: "patches",
                    ..
                }
            )
        },
        "patches",
    );
    let mut c = shear();
    c.solver.max_iterations = 0;
    check(
        c,
        &|e| {
            matches!(
                e,
                BuildError::Solver {
                    field: "max_iterations",
                    ..
                }
            )
        },
        "max_iterations",
    );
}
