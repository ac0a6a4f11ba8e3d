//! Link transforms ⁱ⁻¹Tᵢ for the three link forms, and their differential
//! transformations δT = T⁻¹·∂T/∂x (the paper's Q matrices, Eqs 18–22).
//!
//! * DH (Eq 12): `Rz(θ)·Tz(d)·Tx(a)·Rx(α)`.
//! * NPA-DH (Hayati, Eq 14): `Rz(θ)·Tx(a)·Rx(α)·Ry(β)`. The paper's text says
//!   the last rotation is about x; its own matrix (Eq 14) is the one about
//!   **y**, which is what Hayati's form needs and what we implement.
//! * GDH (Eq 15): `Rz(θ)·Tz(d)·Tx(a)·Rx(α)·Ry(β)`. The paper prints the z
//!   translation as `d·cos β`, which no composition of these elementary
//!   motions produces; the composition gives `d`, and `d` is what we use.
//!   With β = 0 it is DH, with d = 0 it is NPA-DH (tested below).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::frame::{Frame, rot_x, rot_y};

/// How a joint's link transform is parametrised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinkForm {
    /// Standard Denavit–Hartenberg: φ, α, a, d.
    Dh,
    /// Hayati's nearly-parallel-axes form: φ, α, a, β (no d).
    NpaDh,
    /// General form: φ, α, a, d, β.
    Gdh,
}

impl LinkForm {
    /// Whether the form has a link offset `d`.
    pub fn has_d(self) -> bool {
        matches!(self, LinkForm::Dh | LinkForm::Gdh)
    }

    /// Whether the form has a y-twist `β`.
    pub fn has_beta(self) -> bool {
        matches!(self, LinkForm::NpaDh | LinkForm::Gdh)
    }

    /// Name used in robot files.
    pub fn name(self) -> &'static str {
        match self {
            LinkForm::Dh => "dh",
            LinkForm::NpaDh => "npa-dh",
            LinkForm::Gdh => "gdh",
        }
    }
}

/// Geometric link parameters in SI units, for one link transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkGeometry {
    /// Link form.
    pub form: LinkForm,
    /// Joint angle θ (rad), including the joint-model terms.
    pub theta_rad: f64,
    /// Link offset d (m); ignored by NPA-DH.
    pub d_m: f64,
    /// Link length a (m).
    pub a_m: f64,
    /// x-twist α (rad).
    pub alpha_rad: f64,
    /// y-twist β (rad); ignored by DH.
    pub beta_rad: f64,
}

impl LinkGeometry {
    fn d_eff(&self) -> f64 {
        if self.form.has_d() { self.d_m } else { 0.0 }
    }

    fn beta_eff(&self) -> f64 {
        if self.form.has_beta() {
            self.beta_rad
        } else {
            0.0
        }
    }

    /// Sines and cosines of the constant angles α and β.
    pub fn twist_trig(&self) -> TwistTrig {
        let (sa, ca) = self.alpha_rad.sin_cos();
        let (sb, cb) = self.beta_eff().sin_cos();
        TwistTrig { sa, ca, sb, cb }
    }

    /// The link transform ⁱ⁻¹Tᵢ in closed form (Eqs 12, 14, 15 with the errata
    /// noted in the module docs).
    pub fn transform(&self) -> Frame {
        self.transform_with(&self.twist_trig())
    }

    /// [`LinkGeometry::transform`] with α and β's trigonometry given: it
    /// does not change from pose to pose, and the sines dominate the cost.
    #[inline]
    pub fn transform_with(&self, t: &TwistTrig) -> Frame {
        let (st, ct) = self.theta_rad.sin_cos();
        let TwistTrig { sa, ca, sb, cb } = *t;
        let a = self.a_m;
        match self.form {
            LinkForm::Dh => Frame {
                r: Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca),
                p: Vector3::new(a * ct, a * st, self.d_m),
            },
            LinkForm::NpaDh | LinkForm::Gdh => Frame {
                r: Matrix3::new(
                    -sa * sb * st + cb * ct,
                    -st * ca,
                    sa * cb * st + sb * ct,
                    sa * sb * ct + cb * st,
                    ct * ca,
                    -sa * cb * ct + sb * st,
                    -ca * sb,
                    sa,
                    ca * cb,
                ),
                p: Vector3::new(a * ct, a * st, self.d_eff()),
            },
        }
    }

    /// `Rx(α)·Ry(β)`: the rotation that follows the translations in the chain.
    fn tail_rotation(&self) -> Matrix3<f64> {
        rot_x(self.alpha_rad) * rot_y(self.beta_eff())
    }

    /// Differential transformations of this link, as twists `(v, ω)` in the
    /// link's distal frame {i}: `T⁻¹·∂T/∂x = [[ω]× v; 0 0]`.
    ///
    /// Derivation: for `T = A₁⋯Aₖ` with elementary motion `Aⱼ` of unit twist
    /// ξⱼ, `T⁻¹∂T/∂xⱼ = B⁻¹[ξⱼ]B` with `B = Aⱼ₊₁⋯Aₖ`, i.e. `ω = Bᵣᵀω₀`,
    /// `v = Bᵣᵀ(ω₀ × B_p + v₀)`. For DH this gives the paper's k¹, k², k³
    /// (Eqs 33–37).
    pub fn twists(&self) -> LinkTwists {
        let tail = self.tail_rotation();
        let tail_t = tail.transpose();
        let ez = Vector3::z();
        // θ: B = Tz(d)·Tx(a)·Rx(α)·Ry(β), B_p = (a, 0, d), ez × B_p = (0, a, 0).
        let theta = Twist {
            v: tail_t * Vector3::new(0.0, self.a_m, 0.0),
            w: tail_t * ez,
        };
        // d: B = Tx(a)·Rx(α)·Ry(β).
        let d = Twist {
            v: tail_t * ez,
            w: Vector3::zeros(),
        };
        // a: B = Rx(α)·Ry(β).
        let a = Twist {
            v: tail_t * Vector3::x(),
            w: Vector3::zeros(),
        };
        // α: B = Ry(β).
        let alpha = Twist {
            v: Vector3::zeros(),
            w: rot_y(self.beta_eff()).transpose() * Vector3::x(),
        };
        // β: B = I.
        let beta = Twist {
            v: Vector3::zeros(),
            w: Vector3::y(),
        };
        LinkTwists {
            theta,
            d,
            a,
            alpha,
            beta,
        }
    }
}

/// `sin α, cos α, sin β, cos β` of one link (β = 0 for DH).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwistTrig {
    /// sin α.
    pub sa: f64,
    /// cos α.
    pub ca: f64,
    /// sin β.
    pub sb: f64,
    /// cos β.
    pub cb: f64,
}

/// A differential motion: translation `v` (m per unit) and rotation `w`
/// (rad per unit), both in one stated frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Twist {
    /// Translational part.
    pub v: Vector3<f64>,
    /// Rotational part.
    pub w: Vector3<f64>,
}

impl Twist {
    /// Expresses a twist given in frame {a} in frame {b}, where
    /// `u = ᵃT_b` (coordinates of b in a): `Ad(u⁻¹)·ξ`.
    #[inline]
    pub fn to_child(&self, u: &Frame) -> Twist {
        let rt = u.r.transpose();
        Twist {
            v: rt * (self.w.cross(&u.p) + self.v),
            w: rt * self.w,
        }
    }
}

/// The twists of one link per parameter, in the link's distal frame.
#[derive(Clone, Copy, Debug)]
pub struct LinkTwists {
    /// Joint angle.
    pub theta: Twist,
    /// Link offset d.
    pub d: Twist,
    /// Link length a.
    pub a: Twist,
    /// x-twist α.
    pub alpha: Twist,
    /// y-twist β.
    pub beta: Twist,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::frame::rot_z;
    use approx::assert_relative_eq;

    fn composed(g: &LinkGeometry) -> Frame {
        let rz = Frame {
            r: rot_z(g.theta_rad),
            p: Vector3::zeros(),
        };
        let tz = Frame::translation(Vector3::new(0.0, 0.0, g.d_eff()));
        let tx = Frame::translation(Vector3::new(g.a_m, 0.0, 0.0));
        let rx = Frame {
            r: rot_x(g.alpha_rad),
            p: Vector3::zeros(),
        };
        let ry = Frame {
            r: rot_y(g.beta_eff()),
            p: Vector3::zeros(),
        };
        rz.mul(&tz).mul(&tx).mul(&rx).mul(&ry)
    }

    type Bump = Box<dyn Fn(&mut LinkGeometry, f64)>;

    fn geometry(form: LinkForm) -> LinkGeometry {
        LinkGeometry {
            form,
            theta_rad: 0.7,
            d_m: 0.31,
            a_m: -0.42,
            alpha_rad: 1.2,
            beta_rad: -0.35,
        }
    }

    #[test]
    fn closed_forms_match_elementary_compositions() {
        for form in [LinkForm::Dh, LinkForm::NpaDh, LinkForm::Gdh] {
            let g = geometry(form);
            let t = g.transform();
            let c = composed(&g);
            assert_relative_eq!(t.r, c.r, epsilon = 1e-15);
            assert_relative_eq!(t.p, c.p, epsilon = 1e-15);
        }
    }

    #[test]
    fn gdh_reduces_to_dh_and_npa() {
        let mut g = geometry(LinkForm::Gdh);
        g.beta_rad = 0.0;
        let mut dh = g;
        dh.form = LinkForm::Dh;
        assert_relative_eq!(g.transform().r, dh.transform().r, epsilon = 1e-15);
        assert_relative_eq!(g.transform().p, dh.transform().p, epsilon = 1e-15);

        let mut g = geometry(LinkForm::Gdh);
        g.d_m = 0.0;
        let mut npa = g;
        npa.form = LinkForm::NpaDh;
        npa.d_m = 0.5; // ignored by NPA-DH
        assert_relative_eq!(g.transform().r, npa.transform().r, epsilon = 1e-15);
        assert_relative_eq!(g.transform().p, npa.transform().p, epsilon = 1e-15);
    }

    #[test]
    fn dh_twists_are_the_papers_k_vectors() {
        // Eqs 33, 34, 37: θ → (k¹, k³), a → (k², 0), d → (k³, 0), α → (0, k²).
        let g = geometry(LinkForm::Dh);
        let (sa, ca) = g.alpha_rad.sin_cos();
        let k1 = Vector3::new(0.0, g.a_m * ca, -g.a_m * sa);
        let k2 = Vector3::x();
        let k3 = Vector3::new(0.0, sa, ca);
        let t = g.twists();
        assert_relative_eq!(t.theta.v, k1, epsilon = 1e-15);
        assert_relative_eq!(t.theta.w, k3, epsilon = 1e-15);
        assert_relative_eq!(t.a.v, k2, epsilon = 1e-15);
        assert_relative_eq!(t.d.v, k3, epsilon = 1e-15);
        assert_relative_eq!(t.alpha.w, k2, epsilon = 1e-15);
    }

    #[test]
    fn twists_match_finite_differences_of_the_transform() {
        let h = 1e-6;
        for form in [LinkForm::Dh, LinkForm::NpaDh, LinkForm::Gdh] {
            let g = geometry(form);
            let t0 = g.transform();
            let tw = g.twists();
            let cases: Vec<(Twist, Bump)> = vec![
                (tw.theta, Box::new(|g, e| g.theta_rad += e)),
                (tw.d, Box::new(|g, e| g.d_m += e)),
                (tw.a, Box::new(|g, e| g.a_m += e)),
                (tw.alpha, Box::new(|g, e| g.alpha_rad += e)),
                (tw.beta, Box::new(|g, e| g.beta_rad += e)),
            ];
            for (i, (twist, bump)) in cases.iter().enumerate() {
                if (i == 1 && !form.has_d()) || (i == 4 && !form.has_beta()) {
                    continue;
                }
                let mut gp = g;
                bump(&mut gp, h);
                let mut gm = g;
                bump(&mut gm, -h);
                let (tp, tm) = (gp.transform(), gm.transform());
                // T⁻¹ ∂T: rotation part Rᵀ∂R = [ω]×, translation part Rᵀ∂p = v.
                let dr = (tp.r - tm.r) / (2.0 * h);
                let dp = (tp.p - tm.p) / (2.0 * h);
                let w = super::super::frame::skew_vector(&(t0.r.transpose() * dr));
                let v = t0.r.transpose() * dp;
                assert_relative_eq!(w, twist.w, epsilon = 1e-8);
                assert_relative_eq!(v, twist.v, epsilon = 1e-8);
            }
        }
    }
}
