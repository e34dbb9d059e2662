//! Source operators: recorded logs (and, in `sim`, simulators).

pub mod common;
pub mod humminbird;
pub mod imagenex852;
pub mod oculus;
pub mod oculus_live;
pub mod ping360;
pub mod serial;
pub mod sim_fls_ps;
pub mod sim_msis;
pub mod sim_sidescan;
pub mod sl2;
pub mod xtf;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<xtf::XtfSource>()
        .register::<humminbird::HumminbirdSource>()
        .register::<sl2::Sl2Source>()
        .register::<imagenex852::Source852>()
        .register::<oculus::OculusSource>()
        .register::<oculus_live::OculusLive>()
        .register::<ping360::Ping360Source>()
        .register::<sim_sidescan::SimSidescan>()
        .register::<sim_msis::SimMsis>()
        .register::<sim_fls_ps::SimFlsPs>();
}
