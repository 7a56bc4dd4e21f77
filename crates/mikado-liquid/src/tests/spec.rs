//! The scene type: serde layout, defaults, validation, flags.

use super::square_box;
use crate::{Liquid, LiquidError, LiquidModel, LiquidSpec, DEFAULT_DIAMETER, THESIS_BULK_MODULUS};

#[test]
fn serde_layout_is_flat_and_tagged_by_model() {
    let spec = LiquidSpec::penalty(1e6, 0.01);
    let json = serde_json::to_string(&spec).unwrap();
    assert_eq!(
        json,
        r#"{"model":"penalty","bulk_modulus":1000000.0,"diameter":0.01}"#
    );
    assert_eq!(serde_json::from_str::<LiquidSpec>(&json).unwrap(), spec);
    assert_eq!(
        serde_json::to_string(&LiquidSpec::none()).unwrap(),
        r#"{"model":"none"}"#
    );
    assert_eq!(
        serde_json::to_string(&LiquidSpec::incompressible()).unwrap(),
        r#"{"model":"incompressible"}"#
    );
    // Defaults for omitted parameters.
    let s: LiquidSpec = serde_json::from_str(r#"{"model":"penalty"}"#).unwrap();
    assert_eq!(
        s,
        LiquidSpec::penalty(THESIS_BULK_MODULUS, DEFAULT_DIAMETER)
    );
    let s: LiquidSpec =
        serde_json::from_str(r#"{"model":"incompressible","diameter":0.002}"#).unwrap();
    assert_eq!(
        s.model,
        LiquidModel::Incompressible {
            diameter: Some(0.002)
        }
    );
    assert_eq!(LiquidSpec::default(), LiquidSpec::none());
    // Typos and unknown models are rejected, not ignored.
    assert!(
        serde_json::from_str::<LiquidSpec>(r#"{"model":"penalty","bulk_modulous":1.0}"#).is_err()
    );
    assert!(serde_json::from_str::<LiquidSpec>(r#"{"model":"water"}"#).is_err());
}

#[test]
fn validation_names_field_and_range() {
    for (spec, field) in [
        (LiquidSpec::penalty(0.0, 0.01), "bulk_modulus"),
        (LiquidSpec::penalty(f64::NAN, 0.01), "bulk_modulus"),
        (LiquidSpec::penalty(f64::INFINITY, 0.01), "bulk_modulus"),
        (LiquidSpec::penalty(1.0, -0.01), "diameter"),
        (
            LiquidSpec {
                model: LiquidModel::Incompressible {
                    diameter: Some(f64::NAN),
                },
            },
            "diameter",
        ),
    ] {
        let msg = spec.validate().unwrap_err().to_string();
        assert!(msg.contains(field) && msg.contains("must be"), "{msg}");
    }
    // f ≥ 1 needs the network: 200 filaments of length 1, D = 0.1, in 4 × 4 → f = 1.25.
    let e = LiquidSpec::penalty(1.0, 0.1)
        .build(200.0, square_box())
        .unwrap_err();
    assert!(matches!(e, LiquidError::AreaFractionTooLarge { .. }));
    assert!(e.to_string().contains("< 1"), "{e}");
}

#[test]
fn build_gives_the_right_liquid() {
    let r = square_box();
    assert_eq!(LiquidSpec::none().build(10.0, r).unwrap(), Liquid::None);
    match LiquidSpec::penalty(2.0, 0.01).build(160.0, r).unwrap() {
        Liquid::Penalty(p) => {
            assert_eq!(p.bulk_modulus(), 2.0);
            assert!((p.area_fraction() - 0.1).abs() < 1e-15);
            // energy_liquid: the penalty energy.
            let q = [0.1, 0.0, 0.0];
            assert_eq!(Liquid::Penalty(p).energy(q), p.energy(q));
            assert!(p.energy(q) > 0.0);
        }
        other => panic!("{other:?}"),
    }
    let l = LiquidSpec::incompressible().build(160.0, r).unwrap();
    assert_eq!(l.energy([0.1, -0.2, 0.3]), 0.0);
}

#[test]
fn command_line_flags() {
    assert_eq!(
        LiquidSpec::from_flags("none", None, None).unwrap(),
        LiquidSpec::none()
    );
    assert_eq!(
        LiquidSpec::from_flags("penalty", Some(1e4), None).unwrap(),
        LiquidSpec::penalty(1e4, DEFAULT_DIAMETER)
    );
    assert_eq!(
        LiquidSpec::from_flags("penalty", None, None).unwrap(),
        LiquidSpec::penalty(THESIS_BULK_MODULUS, DEFAULT_DIAMETER)
    );
    let s = LiquidSpec::from_flags("incompressible", None, Some(0.001)).unwrap();
    assert_eq!(s.name(), "incompressible");
    let e = LiquidSpec::from_flags("incompressible", Some(1.0), None).unwrap_err();
    assert!(e.to_string().contains("bulk_modulus"), "{e}");
    let e = LiquidSpec::from_flags("none", None, Some(0.01)).unwrap_err();
    assert!(e.to_string().contains("diameter"), "{e}");
    let e = LiquidSpec::from_flags("water", None, None).unwrap_err();
    assert!(
        e.to_string().contains("none, penalty, incompressible"),
        "{e}"
    );
    let e = LiquidSpec::from_flags("penalty", Some(-3.0), None).unwrap_err();
    assert!(e.to_string().contains("bulk_modulus"), "{e}");
}

/// The TOML layout of a scene's `[liquid]` table, as the crate docs show it.
#[test]
fn toml_layout() {
    #[derive(serde::Deserialize)]
    struct Scene {
        liquid: LiquidSpec,
    }
    let s: Scene =
        toml::from_str("[liquid]\nmodel = \"penalty\"\nbulk_modulus = 2.15e9\ndiameter = 7e-4\n")
            .unwrap();
    assert_eq!(s.liquid, LiquidSpec::penalty(2.15e9, 7e-4));
    let s: Scene = toml::from_str("[liquid]\nmodel = \"incompressible\"\n").unwrap();
    assert_eq!(s.liquid, LiquidSpec::incompressible());
}
