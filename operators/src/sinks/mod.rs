pub fn register(_r: &mut sonarflow_runtime::Registry) {}
