//! Insert designs on the same femoral component and tray (thesis §3.3.2.1, Figs. 39–40): each
//! compartment of a fixed-bearing insert is a sagittal profile times a coronal dish,
//!
//! ```text
//!     h(x, z) = s(x) + c(z − z_c) + t,
//! ```
//!
//! t the thickness at the dwell point, c the coronal dish (a circular arc of radius R_c within
//! w_c of the compartment's centre, continued by its tangents), and s the sagittal profile: from
//! the dwell point (x = 0, where s = s' = 0) outwards on each side (anterior x > 0, posterior
//! x < 0) a chain of tangent-continuous pieces (C¹), each an arc or a straight line, continued
//! by the last piece's tangent to the rim. On one side, u = |x|, a piece starting at u₀ with
//! height s₀ and slope tan θ₀ gives
//!
//! ```text
//!     arc of radius R:  sin θ = sin θ₀ + (u − u₀)/R,  s = s₀ + R (cos θ₀ − cos θ),
//!                       s' = tan θ,  s'' = 1 / (R cos³ θ)
//!     line:             s = s₀ + tan θ₀ (u − u₀),  s' = tan θ₀,  s'' = 0
//! ```
//!
//! (an arc from the dwell point, θ₀ = 0, is the dish s = R − √(R² − u²)). The designs:
//!
//! * **standard** (the TKA-balancing implant, [`ImplantParams`]'s own fields): one arc of radius
//!   `insert_sagittal_radius` over the whole depth.
//! * **ultra-congruent (UC)**: symmetric, both compartments a dwell arc of 46 mm over ±9 mm,
//!   an anterior lip arc of 40 mm and a posterior one of 30 mm (12 mm each); coronal 22 mm.
//! * **medial-pivot (MP)**: medial more congruent than UC (dwell 43 mm, anterior 45 mm,
//!   posterior 30 mm); lateral a flat middle (±6 mm), a low anterior lip (80 mm arc) and a
//!   slightly higher posterior one of smaller radius (21 mm arc); both coronal radii 21 mm,
//!   slightly smaller than UC's.
//!
//! The numbers are genu's reading of Fig. 40 (the thesis gives no dimensions) for the medium
//! component (distal radius 42 mm, posterior 22 mm, coronal 20 mm): seated in extension, the
//! condyle clears every lip (a test), the lips' heights at the rim (23 mm from the dwell) are
//! UC 6.5 mm anterior and 7.7 mm posterior, MP medial 6.5 and 8.4, MP lateral 1.8 and 8.3.

use crate::geometry::implant::{arc_line, ImplantParams, Side};

/// One piece of a sagittal profile (mm), from where the previous one ends outwards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Piece {
    /// A circular arc of this radius, tangent to what precedes it, over this length along x.
    Arc {
        /// Radius (mm).
        radius: f64,
        /// Length along x (mm).
        length: f64,
    },
    /// A straight line along the preceding tangent, over this length along x.
    Line {
        /// Length along x (mm).
        length: f64,
    },
}

impl Piece {
    fn length(&self) -> f64 {
        match *self {
            Piece::Arc { length, .. } | Piece::Line { length } => length,
        }
    }

    fn scaled(&self, f: f64) -> Piece {
        match *self {
            Piece::Arc { radius, length } => Piece::Arc {
                radius: radius * f,
                length: length * f,
            },
            Piece::Line { length } => Piece::Line { length: length * f },
        }
    }
}

/// A compartment's sagittal profile: the pieces from the dwell point anteriorly and
/// posteriorly (any length unit; see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct SagittalProfile {
    /// From the dwell point towards +x.
    pub anterior: Vec<Piece>,
    /// From the dwell point towards −x.
    pub posterior: Vec<Piece>,
}

impl SagittalProfile {
    /// The same profile with every length multiplied by `f`.
    pub fn scaled(&self, f: f64) -> SagittalProfile {
        SagittalProfile {
            anterior: self.anterior.iter().map(|p| p.scaled(f)).collect(),
            posterior: self.posterior.iter().map(|p| p.scaled(f)).collect(),
        }
    }

    /// The height s, slope s' and curvature s'' at x (the profile's unit; see the module doc).
    pub fn at(&self, x: f64) -> (f64, f64, f64) {
        let (pieces, sign) = if x >= 0.0 {
            (&self.anterior, 1.0)
        } else {
            (&self.posterior, -1.0)
        };
        let u = x.abs();
        // an arc from the dwell point alone, or while on it: the dish, as `arc_line` writes it
        if let Some(&Piece::Arc { radius, length }) = pieces.first() {
            if pieces.len() == 1 || u <= length {
                return arc_line(x, radius, length);
            }
        }
        let (mut u0, mut s0, mut sin0) = (0.0, 0.0, 0.0_f64);
        for piece in pieces {
            let end = u0 + piece.length();
            let e = u.min(end);
            let cos0 = (1.0 - sin0 * sin0).sqrt();
            let (s, sin) = match *piece {
                Piece::Arc { radius, .. } => {
                    let sin = sin0 + (e - u0) / radius;
                    (s0 + radius * (cos0 - (1.0 - sin * sin).sqrt()), sin)
                }
                Piece::Line { .. } => (s0 + sin0 / cos0 * (e - u0), sin0),
            };
            if u <= end {
                let cos = (1.0 - sin * sin).sqrt();
                let curv = match *piece {
                    Piece::Arc { radius, .. } => 1.0 / (radius * cos * cos * cos),
                    Piece::Line { .. } => 0.0,
                };
                return (s, sign * sin / cos, curv);
            }
            (u0, s0, sin0) = (end, s, sin);
        }
        // beyond the last piece: its tangent
        let cos0 = (1.0 - sin0 * sin0).sqrt();
        let slope = sin0 / cos0;
        (s0 + slope * (u - u0), sign * slope, 0.0)
    }

    /// Where an arc would turn past vertical (sin θ reaching 1 within it): the side and the
    /// piece's index, if anywhere.
    pub fn overturned(&self) -> Option<(&'static str, usize)> {
        for (name, pieces) in [("anterior", &self.anterior), ("posterior", &self.posterior)] {
            let mut sin = 0.0;
            for (k, p) in pieces.iter().enumerate() {
                if let Piece::Arc { radius, length } = *p {
                    sin += length / radius;
                    // 0.95: at most ≈ 72° of slope
                    if !(radius > 0.0 && sin < 0.95) {
                        return Some((name, k));
                    }
                }
            }
        }
        None
    }

    /// The radius of the arc at the dwell point (None for a line: a flat dwell).
    pub fn dwell_radius(&self) -> Option<f64> {
        match self.anterior.first() {
            Some(Piece::Arc { radius, .. }) => Some(*radius),
            _ => None,
        }
    }
}

/// One compartment of an insert design (mm): its sagittal profile and coronal dish.
#[derive(Debug, Clone, PartialEq)]
pub struct Compartment {
    /// Sagittal profile.
    pub sagittal: SagittalProfile,
    /// Coronal dish radius (mm).
    pub coronal_radius: f64,
    /// Half-width of the coronal dish's circular part (mm).
    pub dish_half_width: f64,
}

impl Compartment {
    /// The same compartment with every length multiplied by `f`.
    pub fn scaled(&self, f: f64) -> Compartment {
        Compartment {
            sagittal: self.sagittal.scaled(f),
            coronal_radius: self.coronal_radius * f,
            dish_half_width: self.dish_half_width * f,
        }
    }

    /// The height above the dwell point's level at (x, z − z_c) (the unit of the profile):
    /// s(x) + c(z − z_c).
    pub fn height(&self, x: f64, dz: f64) -> f64 {
        self.sagittal.at(x).0 + arc_line(dz, self.coronal_radius, self.dish_half_width).0
    }
}

/// A fixed-bearing insert design other than the standard dish: its two compartments (mm, for
/// the femoral component it is given with).
#[derive(Debug, Clone, PartialEq)]
pub struct InsertDesign {
    /// Short name (`mp`, `uc`).
    pub name: &'static str,
    /// Medial compartment.
    pub medial: Compartment,
    /// Lateral compartment.
    pub lateral: Compartment,
}

/// The designs genu builds in, by short name: `standard` (None: the dish of
/// [`ImplantParams`]' own fields), `mp`, `uc`.
pub const DESIGNS: [&str; 3] = ["standard", "mp", "uc"];

impl InsertDesign {
    /// The design named `name` for the medium component (None for `standard` and for an
    /// unknown name: see [`InsertDesign::known`]).
    pub fn named(name: &str) -> Option<InsertDesign> {
        match name {
            "mp" => Some(InsertDesign::medial_pivot()),
            "uc" => Some(InsertDesign::ultra_congruent()),
            _ => None,
        }
    }

    /// Whether `name` is one of [`DESIGNS`].
    pub fn known(name: &str) -> bool {
        DESIGNS.contains(&name)
    }

    /// The ultra-congruent insert (see the module doc).
    pub fn ultra_congruent() -> InsertDesign {
        let c = Compartment {
            sagittal: SagittalProfile {
                anterior: vec![
                    Piece::Arc {
                        radius: 46.0,
                        length: 9.0,
                    },
                    Piece::Arc {
                        radius: 40.0,
                        length: 12.0,
                    },
                ],
                posterior: vec![
                    Piece::Arc {
                        radius: 46.0,
                        length: 9.0,
                    },
                    Piece::Arc {
                        radius: 30.0,
                        length: 12.0,
                    },
                ],
            },
            coronal_radius: 22.0,
            dish_half_width: 12.0,
        };
        InsertDesign {
            name: "uc",
            medial: c.clone(),
            lateral: c,
        }
    }

    /// The medial-pivot insert (see the module doc).
    pub fn medial_pivot() -> InsertDesign {
        InsertDesign {
            name: "mp",
            medial: Compartment {
                sagittal: SagittalProfile {
                    anterior: vec![
                        Piece::Arc {
                            radius: 43.0,
                            length: 9.0,
                        },
                        Piece::Arc {
                            radius: 45.0,
                            length: 12.0,
                        },
                    ],
                    posterior: vec![
                        Piece::Arc {
                            radius: 43.0,
                            length: 9.0,
                        },
                        Piece::Arc {
                            radius: 30.0,
                            length: 12.0,
                        },
                    ],
                },
                coronal_radius: 21.0,
                dish_half_width: 12.0,
            },
            lateral: Compartment {
                sagittal: SagittalProfile {
                    anterior: vec![
                        Piece::Line { length: 6.0 },
                        Piece::Arc {
                            radius: 80.0,
                            length: 14.0,
                        },
                    ],
                    posterior: vec![
                        Piece::Line { length: 6.0 },
                        Piece::Arc {
                            radius: 21.0,
                            length: 15.0,
                        },
                    ],
                },
                coronal_radius: 21.0,
                dish_half_width: 12.0,
            },
        }
    }

    /// The compartment on `side`.
    pub fn compartment(&self, side: Side) -> &Compartment {
        match side {
            Side::Medial => &self.medial,
            Side::Lateral => &self.lateral,
        }
    }

    /// The same design with every length multiplied by `f`.
    pub fn scaled(&self, f: f64) -> InsertDesign {
        InsertDesign {
            name: self.name,
            medial: self.medial.scaled(f),
            lateral: self.lateral.scaled(f),
        }
    }
}

impl ImplantParams {
    /// The insert compartment on `side` (mm): the design's, or the standard dish (one arc of
    /// `insert_sagittal_radius` over the insert's depth, the coronal dish of
    /// `insert_coronal_radius` within `dish_half_width`).
    pub fn compartment(&self, side: Side) -> Compartment {
        match &self.insert_design {
            Some(d) => d.compartment(side).clone(),
            None => Compartment {
                sagittal: SagittalProfile {
                    anterior: vec![Piece::Arc {
                        radius: self.insert_sagittal_radius,
                        length: self.insert_ap,
                    }],
                    posterior: vec![Piece::Arc {
                        radius: self.insert_sagittal_radius,
                        length: self.insert_ap,
                    }],
                },
                coronal_radius: self.insert_coronal_radius,
                dish_half_width: self.dish_half_width,
            },
        }
    }

    /// Per compartment, the conformity ratios R_femur / R_insert: coronal (R_c over the dish),
    /// sagittal (the distal radius over the dwell arc's; 0 for a flat dwell).
    pub fn compartment_conformity(&self, side: Side) -> (f64, f64) {
        let c = self.compartment(side);
        (
            self.coronal_radius / c.coronal_radius,
            c.sagittal
                .dwell_radius()
                .map_or(0.0, |r| self.distal_radius / r),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The profile's slope and curvature are its height's derivatives (central differences)
    /// on every piece and beyond, on both sides.
    #[test]
    fn the_profile_is_c1_with_its_derivatives() {
        for d in [
            InsertDesign::medial_pivot(),
            InsertDesign::ultra_congruent(),
        ] {
            for c in [&d.medial, &d.lateral] {
                let s = &c.sagittal;
                assert!(s.overturned().is_none());
                for k in -2500..=2500 {
                    let x = k as f64 * 0.01 + 0.003;
                    let h = 1e-5;
                    let (f, f1, f2) = s.at(x);
                    let (fp, f1p, _) = s.at(x + h);
                    let (fm, f1m, _) = s.at(x - h);
                    assert!(
                        ((fp - fm) / (2.0 * h) - f1).abs() < 1e-7,
                        "{} x {x}",
                        d.name
                    );
                    // the curvature jumps at a piece's ends: compare away from them
                    if ((f1p - f1m) / (2.0 * h) - f2).abs() > 1e-5 {
                        let near_end = [6.0, 9.0, 20.0, 21.0]
                            .iter()
                            .any(|e: &f64| (x.abs() - e).abs() < 2e-5);
                        assert!(
                            near_end,
                            "{} x {x}: {f2} against {}",
                            d.name,
                            (f1p - f1m) / 2e-5
                        );
                    }
                    assert!(f >= 0.0);
                }
                // continuous across every piece's end (C¹: height and slope)
                for e in [6.0, 9.0, 20.0, 21.0, -6.0, -9.0, -20.0, -21.0] {
                    let (a, a1, _) = s.at(e - 1e-9);
                    let (b, b1, _) = s.at(e + 1e-9);
                    assert!((a - b).abs() < 1e-8 && (a1 - b1).abs() < 1e-7, "{e}");
                }
            }
        }
    }

    /// An arc from the dwell point is the circle s = R − √(R² − x²); a line after a flat dwell
    /// stays at zero; an arc after it rises as the circle tangent at its start.
    #[test]
    fn pieces_are_their_closed_forms() {
        let p = SagittalProfile {
            anterior: vec![
                Piece::Line { length: 5.0 },
                Piece::Arc {
                    radius: 20.0,
                    length: 10.0,
                },
            ],
            posterior: vec![Piece::Arc {
                radius: 30.0,
                length: 40.0,
            }],
        };
        assert_eq!(p.at(3.0), (0.0, 0.0, 0.0));
        let (s, s1, s2) = p.at(12.0);
        let u: f64 = 7.0;
        assert!((s - (20.0 - (400.0 - u * u).sqrt())).abs() < 1e-12);
        assert!((s1 - u / (400.0 - u * u).sqrt()).abs() < 1e-12);
        assert!((s2 - 400.0 / (400.0 - u * u).powf(1.5)).abs() < 1e-12);
        // beyond: the tangent at 10 mm along the arc
        let (s_end, slope, _) = p.at(15.0);
        assert!((p.at(18.0).0 - (s_end + 3.0 * slope)).abs() < 1e-12);
        let (s, _, _) = p.at(-12.0);
        assert!((s - (30.0 - (900.0 - 144.0f64).sqrt())).abs() < 1e-12);
    }

    /// The standard compartment is the dish `arc_line` writes, bit for bit (the TKA results
    /// stay the same).
    #[test]
    fn the_standard_compartment_is_the_dish() {
        let ip = ImplantParams::default();
        let c = ip.compartment(Side::Medial);
        for k in -230..=230 {
            let x = k as f64 * 0.1;
            assert_eq!(
                c.sagittal.at(x),
                arc_line(x, ip.insert_sagittal_radius, ip.insert_ap)
            );
        }
    }

    /// Thesis Fig. 40's relations: MP medial more congruent than UC; MP lateral flat in the
    /// middle, a lower anterior and a higher posterior lip than UC's; MP's coronal radii
    /// smaller than UC's.
    #[test]
    fn the_designs_keep_the_relations_of_fig_40() {
        let (mp, uc) = (
            InsertDesign::medial_pivot(),
            InsertDesign::ultra_congruent(),
        );
        let ip = |d: &InsertDesign| ImplantParams {
            insert_design: Some(d.clone()),
            ..ImplantParams::default()
        };
        let (cm, cu) = (ip(&mp), ip(&uc));
        assert!(
            cm.compartment_conformity(Side::Medial).1 > cu.compartment_conformity(Side::Medial).1
        );
        assert_eq!(cm.compartment_conformity(Side::Lateral).1, 0.0);
        let rim = 23.0;
        let (l, u) = (&mp.lateral.sagittal, &uc.lateral.sagittal);
        assert!(l.at(rim).0 < 0.5 * u.at(rim).0, "a much lower anterior lip");
        let (hl, hu) = (l.at(-rim).0, u.at(-rim).0);
        assert!(
            hl > hu && hl < hu + 1.0,
            "a slightly higher posterior lip: {hl} vs {hu}"
        );
        let lip_radius = |s: &SagittalProfile| match s.posterior[1] {
            Piece::Arc { radius, .. } => radius,
            Piece::Line { .. } => f64::INFINITY,
        };
        assert!(lip_radius(l) < lip_radius(u), "of a smaller radius");
        assert_eq!(l.at(4.0).0, 0.0, "flat middle");
        for side in [Side::Medial, Side::Lateral] {
            assert!(mp.compartment(side).coronal_radius < uc.compartment(side).coronal_radius);
            assert!(mp.compartment(side).coronal_radius > ImplantParams::default().coronal_radius);
        }
        // scaled designs scale every length
        let s = uc.scaled(1.21);
        assert!(
            (s.medial.sagittal.at(1.21 * 15.0).0 - 1.21 * uc.medial.sagittal.at(15.0).0).abs()
                < 1e-12
        );
    }

    /// Seated in extension (the condyle's distal point on the dwell point), each design's
    /// compartment lies under its condyle everywhere: the closed-form depth of the insert's
    /// surface in the condyle is ≤ 0 over the whole half (a 0.25 mm scan), 0 at the dwell.
    #[test]
    fn seated_in_extension_the_condyles_clear_every_lip() {
        use crate::geometry::implant_surface::{depth_field, CondyleSurface, InsertSurface};
        use crate::mech::Pose;
        for d in [
            InsertDesign::medial_pivot(),
            InsertDesign::ultra_congruent(),
        ] {
            let ip = ImplantParams {
                insert_design: Some(d.clone()),
                ..ImplantParams::default()
            };
            for side in [Side::Medial, Side::Lateral] {
                let (c, ins) = (
                    CondyleSurface::new(&ip, side),
                    InsertSurface::new(&ip, side),
                );
                let ((px, py), _) = ip.profile(0.0);
                let femur_from_insert = Pose {
                    r: crate::math::Mat3::identity(),
                    p: crate::math::Vec3::new(px, py - ip.insert_thickness, 0.0) * 1e-3,
                };
                let at_dwell = depth_field(&c, &ins, &femur_from_insert, [0.0, ins.zc]);
                assert!(
                    at_dwell.depth.abs() < 1e-12,
                    "{}: {}",
                    d.name,
                    at_dwell.depth
                );
                let mut worst = f64::NEG_INFINITY;
                for i in 0..=184 {
                    for k in 0..=140 {
                        let x = ins.lo[0] + (ins.hi[0] - ins.lo[0]) * i as f64 / 184.0;
                        let z = ins.lo[1] + (ins.hi[1] - ins.lo[1]) * k as f64 / 140.0;
                        worst = worst.max(depth_field(&c, &ins, &femur_from_insert, [x, z]).depth);
                    }
                }
                assert!(
                    worst < 1e-9,
                    "{} {side:?}: {:.3} µm deep",
                    d.name,
                    worst * 1e6
                );
            }
        }
    }
}
