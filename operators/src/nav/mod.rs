//! Navigation filters: the dead reckoning and USBL position estimates of *Underwater feature
//! extraction and pillar mapping*, Section II.

pub mod dr_ekf;
pub mod ops;
pub mod usbl_kf;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<ops::DrEkfNode>()
        .register::<ops::UsblKfNode>();
}
