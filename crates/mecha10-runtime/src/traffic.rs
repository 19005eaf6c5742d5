//! A node process's answer to "what are your nodes sending and receiving?": a zenoh
//! queryable on [`traffic_key`](mecha10_core::traffic::traffic_key) that replies with the
//! [`TrafficSnapshot`](mecha10_core::TrafficSnapshot)s of the nodes it runs, read by
//! `mecha10 dev`'s dashboard and `mecha10 nodes list`. Nothing is sent unless someone asks.

use mecha10_core::Traffic;
use mecha10_messaging::Bus;
use zenoh::Wait as _;

/// Answers traffic queries for `nodes` for as long as the returned handle lives; `None` (and
/// nothing lost but the numbers) when the bus has no zenoh session or the declaration fails.
pub(crate) async fn serve(bus: &Bus, nodes: Vec<Traffic>) -> Option<zenoh::query::Queryable<()>> {
    let session = bus.zenoh_session()?;
    let key = mecha10_core::traffic::traffic_key(&session.zid().to_string());
    let declared = session
        .declare_queryable(key)
        .callback(move |query| {
            let snapshots: Vec<_> = nodes.iter().filter_map(Traffic::snapshot).collect();
            let body = serde_json::to_string(&snapshots).unwrap_or_else(|_| "[]".into());
            if let Err(e) = query.reply(query.key_expr().clone(), body).wait() {
                tracing::debug!("answering a traffic query: {e}");
            }
        })
        .await;
    match declared {
        Ok(queryable) => Some(queryable),
        Err(e) => {
            tracing::debug!("not answering traffic queries: {e}");
            None
        }
    }
}
