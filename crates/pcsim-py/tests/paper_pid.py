"""The paper's PID (Eq. 6, discrete, derivative filtered with Tf), written in Python."""


class PaperPid:
    def __init__(self, ts, kp=3.7, ki=7.5, kd=0.0049, tf=None, scale=1.0):
        self.ts, self.tf = ts, 3.0 * ts if tf is None else tf
        self.kp, self.ki, self.kd = kp * scale, ki * scale, kd * scale
        self.i = self.d = self.e1 = 0.0

    def __call__(self, obs):
        e = obs.error_n
        self.d = (self.tf * self.d + (e - self.e1)) / (self.tf + self.ts)
        self.i, self.e1 = self.i + self.ts * e, e
        return 0.0 - (self.kp * e + self.ki * self.i + self.kd * self.d)
