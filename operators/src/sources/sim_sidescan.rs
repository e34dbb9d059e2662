//! `source.sim.sidescan`: the side-scan simulator (see `sim::sidescan`) as a source.

use crate::msg::{LandmarkList, NavState, SidescanPing};
use crate::sim::sidescan::{SideScanSim, SimConfig};
use async_trait::async_trait;
use sonarflow_runtime::{
    BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext,
};

pub struct SimSidescan {
    sim: SideScanSim,
}

const PINGS: Out<SidescanPing> = Out::new("pings", "side-scan pings");
const NAV: Out<NavState> = Out::new("nav", "true navigation at each ping");
const NAV_DR: Out<NavState> = Out::new("nav_dr", "dead-reckoned navigation at each ping (drifts)");
const PING_NAV: Out<NavState> = Out::new(
    "ping_nav",
    "the navigation the pings carry (nav or nav_dr, as ping_nav says), for evaluating in its frame",
);
const TRUTH: Out<LandmarkList> = Out::new(
    "truth",
    "the ground-truth landmarks, once, at the first ping",
);

impl Operator for SimSidescan {
    const NAME: &'static str = "source.sim.sidescan";
    const SUMMARY: &'static str = "Simulated side-scan survey with ground truth (seabed, objects, lawnmower, speckle, shadows)";
    const KIND: Kind = Kind::Source;
    type Config = SimConfig;

    fn outputs() -> Vec<PortSpec> {
        vec![
            PINGS.spec(),
            NAV.spec(),
            NAV_DR.spec(),
            PING_NAV.spec(),
            TRUTH.spec(),
        ]
    }

    fn build(c: SimConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Source(Box::new(SimSidescan {
            sim: SideScanSim::new(c)?,
        })))
    }
}

#[async_trait]
impl Source for SimSidescan {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let n = self.sim.num_pings();
        ctx.set_length(n);
        let t0 = self.sim.ping_time(0);
        let ping_nav = ctx.out.is_connected(&PING_NAV);
        ctx.out.send(&TRUTH, t0, self.sim.truth()).await;
        for k in 0..n {
            let t = self.sim.ping_time(k);
            if !ctx.pace(t).await {
                break;
            }
            let p = self.sim.ping(k);
            if ping_nav {
                if let Some(nav) = &p.ping.nav {
                    ctx.out.send(&PING_NAV, t, nav.clone()).await;
                }
            }
            ctx.out.send(&NAV, t, p.truth).await;
            ctx.out.send(&NAV_DR, t, p.dead_reckoning).await;
            ctx.out.send(&PINGS, t, p.ping).await;
            ctx.advance(1);
        }
        Ok(())
    }
}
