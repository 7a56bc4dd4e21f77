//! The curve CSV: header exactly as specified, rows in column order, flushed as written.

use mikado::{curve, CurveRow, CurveWriter, CSV_HEADER};

#[test]
fn header_is_exactly_the_contract() {
    assert_eq!(
        CSV_HEADER,
        "stage,step,gamma,eps1,eps2,U1,U2,U12,lx,ly,sigma1,sigma2,tau,energy_stretch,energy_bend,energy_liquid,newton_iterations,residual,differential_modulus"
    );
    let w = CurveWriter::new(Vec::new()).unwrap();
    assert_eq!(
        String::from_utf8(w.into_inner()).unwrap(),
        format!("{CSV_HEADER}\n")
    );
}

#[test]
fn a_row_has_its_fields_in_column_order_and_reads_back_exactly() {
    let row = CurveRow {
        stage: "shear".into(),
        step: 3,
        gamma: 0.1,
        eps1: 1.0 / 3.0,
        eps2: -2e-17,
        u1: 4.0,
        u2: 5.0,
        u12: 6.0,
        lx: 7.0,
        ly: 8.0,
        sigma1: 9.0,
        sigma2: 10.0,
        tau: 11.0,
        energy_stretch: 12.0,
        energy_bend: 13.0,
        energy_liquid: 0.0,
        newton_iterations: 14,
        residual: 1.5e-12,
        differential_modulus: Some(0.25),
    };
    let mut w = CurveWriter::new(Vec::new()).unwrap();
    w.write_row(&row).unwrap();
    let text = String::from_utf8(w.into_inner()).unwrap();
    assert_eq!(text, curve::to_csv(std::slice::from_ref(&row)));
    let line = text.lines().nth(1).unwrap();
    let fields: Vec<&str> = line.split(',').collect();
    assert_eq!(fields.len(), CSV_HEADER.split(',').count());
    assert_eq!(fields[0], "shear");
    assert_eq!(fields[1], "3");
    assert_eq!(fields[3].parse::<f64>().unwrap(), 1.0 / 3.0);
    assert_eq!(fields[4].parse::<f64>().unwrap(), -2e-17);
    let tail: Vec<f64> = fields[5..16].iter().map(|f| f.parse().unwrap()).collect();
    assert_eq!(
        tail,
        [4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 0.0]
    );
    assert_eq!(fields[16], "14");
    assert_eq!(fields[17].parse::<f64>().unwrap(), 1.5e-12);
    assert_eq!(fields[18].parse::<f64>().unwrap(), 0.25);
    // An undefined differential modulus is an empty last field, never `NaN`.
    let none = CurveRow {
        differential_modulus: None,
        ..row
    };
    let line = none.to_csv();
    let fields: Vec<&str> = line.split(',').collect();
    assert_eq!(fields.len(), CSV_HEADER.split(',').count());
    assert_eq!(fields[17].parse::<f64>().unwrap(), 1.5e-12);
    assert_eq!(fields[18], "", "{line}");
}
